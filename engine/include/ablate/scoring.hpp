#pragma once
// The clinical score of an ablation: tumour removed against healthy tissue damaged, the 3-D
// minimal ablative margin (MAM) and the distance of critical structures to the zone.
//
// Definitions (all distances in physical mm between voxel centres, world = origin +
// direction·diag(spacing)·index; the direction matrix must be orthonormal, so distances depend
// on the spacing only and a rotated grid gives the same physical answers):
//  - A mask is a Volume<uint8_t>; a voxel is inside when its value is non-zero. Voxels outside
//    the grid count as outside every mask.
//  - The surface of a mask is the set of its voxels with at least one of their 6 face
//    neighbours outside the mask: a layer one voxel thin.
//  - The signed distance to the ablation zone A, φ_A(x): for x outside A, +(distance from x to
//    the nearest voxel of A, which is always a surface voxel); for x in A, −(distance from x
//    to the nearest surface voxel of A); 0 on A's surface. It comes from ITK's
//    SignedMaurerDistanceMapImageFilter (Maurer 2003, an exact Euclidean distance transform
//    on the spacing-aware grid) run with A's surface voxels as its sites.
//  - The margin of a tumour-surface voxel t is −φ_A(t): positive where the zone covers t with
//    that much ablated tissue beyond it, 0 where t lies on the zone's surface, negative where t
//    survives (then it is minus the distance to the nearest ablated voxel).
//  - Accuracy: both surfaces are voxel layers lying within one voxel step inside the continuous
//    boundaries the masks sample, so a margin or distance is within one voxel (the largest
//    spacing) of the continuous answer; tests check this on analytic spheres.
// The distance transforms run on a bounding box around tumour ∪ zone (∪ structure, ∪ margin
// for the shell) with one voxel of padding; every site of a transform lies inside its box, so
// the restriction changes no value (engine/scoring/score.cpp gives the argument).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/volume.hpp"

namespace ablate {

class AblationState;

using Mask = Volume<std::uint8_t>;  // non-zero = inside

struct ScoreOptions {
  double marginMm = 5.0;          // clinical target margin: upper edge of the middle bin
  const Mask* planned = nullptr;  // planned zone; when given, Score::dice is filled
  int threads = 0;                // distance-transform work units; 0 = ITK's default
  // Results are identical for every thread count.
};

// Fractions of the tumour-surface voxels by margin m; they sum to 1 when the tumour is not
// empty and are all 0 when it is (no surface). Values within 1e-4 mm of upperEdgeMm count as
// reaching it (float rounding of the distance map).
struct MarginHistogram {
  double belowZero = 0.0;      // m < 0: tumour survives at that point
  double belowMargin = 0.0;    // 0 <= m < upperEdgeMm: covered, margin insufficient
  double atLeastMargin = 0.0;  // m >= upperEdgeMm: complete
  double upperEdgeMm = 5.0;    // ScoreOptions::marginMm
};

struct StructureScore {
  double ablatedMl = 0.0;  // |S ∩ A| in mL
  // min over the structure's voxels s of φ_A(s): > 0 is the gap to the zone (at least one
  // voxel step), 0 when the structure touches the zone's surface, < 0 when it reaches into
  // the zone (minus how deep). Empty when the structure or the zone is empty.
  std::optional<double> minDistanceMm;
};

// The margin histogram's bins (SCORE.md): m < 0, 0 <= m < target, m >= target, where a
// margin within 1e-4 mm of the target reaches it (float rounding of the distance map).
enum class MarginClass { BelowZero, BelowMargin, AtLeastMargin };
[[nodiscard]] MarginClass marginClass(double marginMm, double targetMarginMm);

// One voxel of the tumour's surface with its margin m(t) = −φ_A(t) (SCORE.md) and its outward
// normal (the sum of the unit directions of its face neighbours outside the tumour, normalised).
struct SurfaceMargin {
  glm::ivec3 voxel{0};
  double marginMm = 0.0;  // −infinity when there is no zone
  glm::dvec3 normal{0.0};
};

struct Score {
  double ablatedMl = 0.0;         // |A|
  double tumourMl = 0.0;          // |T|
  double tumourAblatedMl = 0.0;   // |T ∩ A|
  double coverage = 0.0;          // |T ∩ A| / |T| in [0, 1]; 0 when the tumour is empty
  double residualTumourMl = 0.0;  // |T \ A|
  // min over tumour-surface voxels of the margin. Empty when there is no tumour, or no zone
  // (the distance to an empty zone is −∞; marginHistogram then puts everything below zero).
  std::optional<double> minMarginMm;
  MarginHistogram marginHistogram;
  std::vector<SurfaceMargin> surfaceMargins;  // every tumour-surface voxel, in index order
  double healthyAblatedMl = 0.0;  // |A \ T|; tumourAblatedMl + healthyAblatedMl = ablatedMl
  std::map<std::string, StructureScore> structures;  // one entry per critical mask, by name
  // 2|P ∩ A| / (|P| + |A|) with the planned zone P; 1 when both are empty. Empty when no
  // planned zone was given.
  std::optional<double> dice;
};

// Scores an ablation. All masks must share the tumour's grid. Throws InputError naming the
// mask ("score.ablated", "score.critical.<name>", "score.planned") or "score.marginMm"
// (finite, > 0) or "score.threads" (>= 0) when an input is unusable.
[[nodiscard]] Score scoreAblation(const Mask& tumour, const Mask& ablated,
                                  const std::map<std::string, Mask>& critical = {},
                                  const ScoreOptions& options = {});

// The margin shell for slice contours: voxels outside the tumour whose distance to the
// nearest tumour voxel is at most marginMm (+1e-4 mm), i.e. the tumour dilated by marginMm
// (Euclidean, physical mm) minus the tumour. Same grid as the tumour; values 0 or 1.
// Throws InputError ("marginShell.marginMm", "marginShell.tumour") on unusable input.
[[nodiscard]] Mask marginShell(const Mask& tumour, double marginMm = 5.0, int threads = 0);

// Convenience: the ablated voxels of a simulation state (1 = ablated), on its grid.
[[nodiscard]] Mask ablatedMask(const AblationState& state);
// Convenience: voxels whose label equals `value` (1), on the labels' grid.
[[nodiscard]] Mask labelMask(const Volume<std::uint8_t>& labels, std::uint8_t value);

}  // namespace ablate
