#pragma once
// Where a ray's cut-away ends (render.hpp's Cutaway), the one definition the CPU renderer uses
// and the GPU viewer mirrors (raycast.frag.glsl's cutEnd).
#include <cmath>
#include <limits>
#include <optional>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "ablate/ray_box.hpp"
#include "ablate/render.hpp"

namespace ablate::render {

// The ray parameter (mm of travel) up to which a ray is inside the cut: samples at t <= the
// result are focus samples; negative: the ray is never inside it. `oi`/`di` are the ray in
// index space (di in index units per mm), `ow`/`dw` the same ray in world mm.
[[nodiscard]] inline double cutEndMm(const Cutaway& c, const glm::dvec3& oi, const glm::dvec3& di,
                                     const glm::dvec3& ow, const glm::dvec3& dw) {
  if (c.kind == CutawayKind::Box) {
    const std::optional<RayInterval> hit = clipRayToBox(oi, di, c.boxLo, c.boxHi);
    return hit ? hit->tExitMm : -1.0;
  }
  if (c.kind == CutawayKind::Plane) {
    const double s0 = glm::dot(c.normal, ow - c.pointMm);  // > 0: starts in the removed half
    const double s1 = glm::dot(c.normal, dw);
    if (!(s0 > 0.0)) {
      return -1.0;  // starts behind the plane (a ray may not re-enter the cut in this model)
    }
    return s1 < 0.0 ? s0 / -s1 : std::numeric_limits<double>::infinity();
  }
  return -1.0;
}

}  // namespace ablate::render
