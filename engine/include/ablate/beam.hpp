#pragma once
// Beams: one description, a closed set of shapes (std::variant), turned into rays for a tool
// pose. All lengths are mm in world space; angles are degrees.
//
// To add a beam type: add a struct to BeamShape, handle it in castRays() and
// validate() (beam.cpp), and give it a name in beamTypeName().
#include <span>
#include <string>
#include <variant>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/tool_state.hpp"

namespace ablate {

enum class Profile { Uniform, Gaussian };
enum class ApertureShape { Disk, Square };

// Parallel pencil: rays along the tool direction from an aperture centred on the tip.
struct ParallelBeam {
  ApertureShape aperture = ApertureShape::Disk;
  double radiusMm = 5.0;  // disk radius, or half the side of a square
};
// Diverging cone. radiusMm > 0: rays leave an aperture of that radius and spread so the rim
// rays make halfAngleDeg with the axis (virtual apex behind the tip). radiusMm == 0: a point
// source at the tip, `rays` directions spread uniformly over the cone's solid angle.
struct ConeBeam {
  double radiusMm = 0.0;
  double halfAngleDeg = 10.0;
};
// Focused (HIFU): rays from an aperture of radiusMm converge on the focal point
// focusDepthMm ahead of the tip along the axis.
struct FocusedBeam {
  double radiusMm = 30.0;
  double focusDepthMm = 80.0;
};
// RF needle: rays leave the active tip segment [tip − tipLengthMm·dir, tip] in `rays`
// deterministic, well-spread directions (a spherical Fibonacci set).
struct NeedleBeam {
  double tipLengthMm = 20.0;
};

using BeamShape = std::variant<ParallelBeam, ConeBeam, FocusedBeam, NeedleBeam>;

struct BeamSpec {
  BeamShape shape = ParallelBeam{};
  Profile profile = Profile::Uniform;
  double sigmaMm = 0.0;       // Gaussian σ across an aperture (parallel, cone, focused)
  double sigmaDeg = 0.0;      // Gaussian σ in angle (needle: from the plane ⟂ to the shaft;
                              // point cone: from the axis)
  double raySpacingMm = 1.0;  // aperture grid spacing (parallel, cone, focused)
  int rays = 0;               // ray count (needle, point cone)
  void validate(const std::string& where = "beam") const;  // throws InputError
};

[[nodiscard]] const char* beamTypeName(const BeamShape& shape);

struct Ray {
  glm::dvec3 originMm{0.0};
  glm::dvec3 direction{0.0, 0.0, 1.0};  // unit length, world space
  double energyJ = 0.0;
};

// Rays for one time step: `energyJ` (= powerW · dtS) is split over the rays by the profile.
// The pattern is a pure function of the spec and pose: same inputs, same rays, same order.
[[nodiscard]] std::vector<Ray> castRays(const BeamSpec& spec, const ToolState& pose,
                                        double energyJ);

}  // namespace ablate
