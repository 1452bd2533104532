#pragma once
// Where a ray runs inside the grid and how it is cut into steps: shared by the march (which
// splats at the steps' midpoints) and the task graph (which predicts what a march touches).
#include <cmath>
#include <cstdint>

#include <glm/glm.hpp>

#include "ablate/beam.hpp"
#include "ablate/grid.hpp"
#include "ablate/ray_box.hpp"

namespace ablate::detail {

// The part of a ray inside the grid, in index space: p(t) = p0 + t·dir, t in mm along the ray.
struct Clipped {
  glm::dvec3 p0{0.0};
  glm::dvec3 dir{0.0};
  double tEnter = 0.0;
  double tExit = -1.0;
  [[nodiscard]] bool hit() const { return tExit > tEnter; }
};

// The ray against the voxels' box [−0.5, n − 0.5] per axis in index space.
inline Clipped clipToGrid(const Grid& g, const Ray& ray) {
  const glm::dmat3 w2i = g.worldToIndexMatrix();
  Clipped c;
  c.p0 = w2i * (ray.originMm - g.originMm);
  c.dir = w2i * ray.direction;
  const auto in = clipRayToBox(c.p0, c.dir, glm::dvec3(-0.5), glm::dvec3(g.size) - 0.5);
  if (in) {
    c.tEnter = in->tEnterMm;
    c.tExit = in->tExitMm;
  }
  return c;
}

// Step layout along a clipped ray: `full` steps of stepMm, then one shorter step of remMm
// (none when the rest is within 1e-9 of a step or of nothing).
struct Steps {
  std::int64_t full = 0;
  double remMm = 0.0;
};
inline Steps stepsOf(const Clipped& c, double stepMm) {
  const double len = c.tExit - c.tEnter;
  Steps s;
  s.full = std::int64_t(std::floor(len / stepMm));
  s.remMm = len - double(s.full) * stepMm;
  if (s.remMm < 1e-9 * stepMm) {
    s.remMm = 0.0;
  } else if (stepMm - s.remMm < 1e-9 * stepMm) {
    ++s.full;
    s.remMm = 0.0;
  }
  return s;
}

// What one ray did in a step, J; `steps` counts the samples splatted.
struct RayResult {
  double absorbedJ = 0.0;
  double escapedJ = 0.0;
  double cutoffJ = 0.0;
  std::uint64_t steps = 0;
};

}  // namespace ablate::detail
