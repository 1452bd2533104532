#pragma once
// Deposition cases with closed-form answers, parameterised by the numerical settings, so the
// speed-against-error study (`ablate bench`) and the tests share one definition of each case.
// Each case returns the measured quantity, its exact value and the wall time of deposition only
// (state construction and ray casting are excluded: they are not per-step work).
#include <limits>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"

namespace ablate::exact {

// The numerical knobs of one run. Lengths relative to the voxel size h keep a family of settings
// comparable across resolutions.
struct Knobs {
  double voxelMm = 0.5;           // h, isotropic
  double raySpacingFactor = 0.5;  // ray spacing = factor · h
  double stepFactor = 0.5;        // step = factor · h
  SplatKernel kernel;
  EnergyPrecision precision = EnergyPrecision::Double;
  int threads = 1;
  [[nodiscard]] DepositionSettings deposition() const;
};

struct Outcome {
  double value = 0.0;  // what the discrete model gives (mm or mm³)
  double exact = 0.0;  // the closed form
  // Wall time of one deposition step, the fastest of the case's runs (robust on a busy machine).
  double depositS = std::numeric_limits<double>::infinity();
  std::uint64_t stateHash = 0;  // of the last run, for thread-count checks
  [[nodiscard]] double relativeError() const;
};

// A box of one homogeneous tissue (class 1, μ per mm, threshold J/mL) of voxel size h mm.
[[nodiscard]] AblationState homogeneousBlock(glm::ivec3 size, double voxelMm, double muPerMm,
                                             double thresholdJPerMl, EnergyPrecision precision);
[[nodiscard]] ToolState poseAt(glm::dvec3 tipMm, glm::dvec3 direction);

// Parallel uniform beam of fluence F J/mm² normally into a half-space (μ = 0.5 /mm, e_th = 1
// J/mm³): ablated depth d = F/e_th − 1/μ = 8 mm. The discrete depth is averaged over
// `fluenceOffsets` fluences spread over one voxel's quantisation period, so the error measures
// the model, not where the front falls inside a voxel.
[[nodiscard]] Outcome halfSpaceDepth(const Knobs& k, int fluenceOffsets = 8);

// Gaussian parallel beam (σ = 2 mm, peak fluence 10 J/mm², μ = 0.5 /mm, e_th = 1 J/mm³) at
// `incidenceDeg` into a half-space: V = Q/e_th − (2πσ²/μ)(1 + ln(F0 μ/e_th)) mm³, for any
// incidence. Averaged over `offsets` sub-voxel shifts of the beam axis.
[[nodiscard]] Outcome gaussianBeamVolume(const Knobs& k, double incidenceDeg, int offsets = 4);

// One ray along a chain of voxels of size h (the voxels' own step): τ J per mm of chain to
// ablate, μ = 0.25 /mm, Q = 20 J. Continuum ablated length L = Q/τ − 1/μ = 16 mm; the discrete
// length n·h with n = ⌊Q/(τh) − 1/α⌋ + 1, averaged exactly over energies in one quantisation
// period [Q, Q + τh) (bisection around the count's jumps), approaches the continuum's average
// as L − μh²/12: order 2. raySpacingFactor does not apply (one ray).
[[nodiscard]] Outcome chainLength(const Knobs& k);

}  // namespace ablate::exact
