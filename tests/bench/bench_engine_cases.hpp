#pragma once
// The deposition benchmarks' cases, shared by ablate_bench_engine and
// ablate_bench_engine_pairs: the beams, their poses and the volume they run through.
#include <memory>
#include <string>
#include <vector>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"

namespace ablate::bench {

struct BeamCase {
  std::string name;
  BeamSpec spec;
  bool inside;  // needle: the tip sits in the volume's centre
};

inline std::vector<BeamCase> beams() {
  std::vector<BeamCase> v;
  for (int side : {64, 128}) {
    BeamSpec p;
    p.shape = ParallelBeam{ApertureShape::Square, 0.5 * (side - 1)};
    p.raySpacingMm = 1.0;
    v.push_back({"parallel" + std::to_string(side), p, false});
  }
  BeamSpec c;
  c.shape = ConeBeam{8.0, 20.0};
  c.raySpacingMm = 0.125;
  v.push_back({"cone", c, false});
  BeamSpec f;
  f.shape = FocusedBeam{40.0, 100.0};
  f.raySpacingMm = 0.6;
  v.push_back({"focused", f, false});
  BeamSpec nd;
  nd.shape = NeedleBeam{20.0};
  nd.rays = 16384;
  v.push_back({"needle", nd, true});
  return v;
}

// One soft tissue of 1 mm voxels that never saturates; by default it attenuates so little
// that every ray crosses the whole volume and the cost per step is measured at its steady
// state (a larger muPerMm cuts the rays off inside).
inline std::shared_ptr<AblationState> softVolume(glm::ivec3 n, double muPerMm = 1e-4) {
  Grid g;
  g.size = n;
  g.spacingMm = glm::dvec3(1.0);
  TissueTable t;
  t.tissues.push_back({"air", 0.0, 0.0, false});
  t.tissues.push_back({"soft", muPerMm, 1e9, false});
  return std::make_shared<AblationState>(ClassVolume(g, std::uint8_t{1}), t);
}

// The beam along +z, entering through the z = −1 face off the voxel lattice (so every splat
// really spreads over eight voxels), or for the needle with its tip near the centre; moved
// by shiftMm along x.
inline std::vector<Ray> raysFor(const BeamCase& b, glm::ivec3 n, double shiftMm = 0.0) {
  const glm::dvec3 c = glm::dvec3(n - 1) * 0.5;
  ToolState pose;
  pose.orientation = orientationFromDirection({0.0, 0.0, 1.0});
  pose.tipMm = b.inside ? c + glm::dvec3(0.37, 0.21, 0.0) : glm::dvec3(c.x + 0.37, c.y + 0.21, -1.0);
  pose.tipMm.x += shiftMm;
  return castRays(b.spec, pose, 1.0);
}

}  // namespace ablate::bench
