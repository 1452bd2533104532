#pragma once
// Ray/box clipping, the one definition shared by deposition, the CPU renderer and (as the
// same arithmetic in GLSL) the GPU viewer.

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include <glm/vec3.hpp>

namespace ablate {

// The parameter interval [tEnterMm, tExitMm] of a ray inside a box; tEnterMm < tExitMm.
struct RayInterval {
  double tEnterMm = 0.0;
  double tExitMm = 0.0;
};

// The part t ≥ 0 of p(t) = origin + t·dir inside the axis-aligned box [lo, hi] (slab method),
// or nothing when the ray misses it. An axis whose |dir| ≤ parallelEps is treated as
// parallel to its slab: the ray is inside it everywhere or nowhere.
[[nodiscard]] inline std::optional<RayInterval> clipRayToBox(const glm::dvec3& origin,
                                                             const glm::dvec3& dir,
                                                             const glm::dvec3& lo,
                                                             const glm::dvec3& hi,
                                                             double parallelEps = 0.0) {
  double t0 = 0.0;  // rays start at their origin
  double t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) <= parallelEps) {
      if (origin[a] < lo[a] || origin[a] > hi[a]) {
        return std::nullopt;
      }
      continue;
    }
    double ta = (lo[a] - origin[a]) / dir[a];
    double tb = (hi[a] - origin[a]) / dir[a];
    if (ta > tb) {
      std::swap(ta, tb);
    }
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t1 > t0)) {
    return std::nullopt;
  }
  return RayInterval{t0, t1};
}

}  // namespace ablate
