#pragma once
// Analytic shapes and a brute-force reference for the scoring tests.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "ablate/scoring.hpp"

namespace ablate::testing {

// A grid of `size` voxels centred on the world origin.
inline Grid centredGrid(glm::ivec3 size, glm::dvec3 spacingMm,
                        glm::dmat3 direction = glm::dmat3(1.0)) {
  Grid g;
  g.size = size;
  g.spacingMm = spacingMm;
  g.direction = direction;
  g.originMm = glm::dvec3(0.0);
  g.originMm = -(g.indexToWorld(glm::dvec3(size - 1) * 0.5));
  return g;
}

// Voxels whose centre lies within radiusMm of centreMm (world mm).
inline Mask sphereMask(const Grid& g, glm::dvec3 centreMm, double radiusMm) {
  Mask m(g, 0);
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i)
        if (glm::length(g.indexToWorld(glm::dvec3(i, j, k)) - centreMm) <= radiusMm)
          m.at(i, j, k) = 1;
  return m;
}

inline Mask unite(const Mask& a, const Mask& b) {
  Mask m(a.grid(), 0);
  for (std::size_t v = 0; v < m.size(); ++v) {
    m[v] = (a[v] != 0 || b[v] != 0) ? 1 : 0;
  }
  return m;
}

inline double sphereMl(double radiusMm) {
  return 4.0 / 3.0 * std::numbers::pi * radiusMm * radiusMm * radiusMm * 1e-3;
}

// Brute force, straight from the definitions in scoring.hpp.
inline bool in(const Mask& m, int i, int j, int k) {
  return m.grid().contains(i, j, k) && m.at(i, j, k) != 0;
}
inline bool surface(const Mask& m, int i, int j, int k) {
  return in(m, i, j, k) && (!in(m, i - 1, j, k) || !in(m, i + 1, j, k) || !in(m, i, j - 1, k) ||
                            !in(m, i, j + 1, k) || !in(m, i, j, k - 1) || !in(m, i, j, k + 1));
}
inline double distMm(const Grid& g, glm::ivec3 a, glm::ivec3 b) {
  return glm::length(glm::dvec3(a - b) * g.spacingMm);
}
// φ_A(p): + distance to the nearest voxel of A outside A, − distance to A's surface inside.
inline double phi(const Mask& a, glm::ivec3 p) {
  const Grid& g = a.grid();
  const bool inside = in(a, p.x, p.y, p.z);
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i)
        if (inside ? surface(a, i, j, k) : in(a, i, j, k))
          best = std::min(best, distMm(g, p, {i, j, k}));
  return inside ? -best : best;
}

}  // namespace ablate::testing
