#include "ablate/grid.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/glm.hpp>

#include "ablate/error.hpp"

namespace ablate {

void Grid::validate(const char* what) const {
  const std::string w(what);
  for (int a = 0; a < 3; ++a) {
    if (size[a] <= 0) {
      throw InputError(w + ".size", "every dimension must be > 0, got " + std::to_string(size[a]));
    }
    if (!(spacingMm[a] > 0.0) || !std::isfinite(spacingMm[a])) {
      throw InputError(w + ".spacingMm", "every spacing must be finite and > 0 mm, got " +
                                             std::to_string(spacingMm[a]));
    }
    if (!std::isfinite(originMm[a])) {
      throw InputError(w + ".originMm", "must be finite");
    }
  }
  const double det = glm::determinant(direction);
  if (!std::isfinite(det) || std::abs(std::abs(det) - 1.0) > 1e-3) {
    throw InputError(w + ".direction", "must be a rotation or reflection (|det| = 1), got det " +
                                           std::to_string(det));
  }
}

double Grid::minSpacingMm() const {
  return std::min({spacingMm.x, spacingMm.y, spacingMm.z});
}

glm::ivec3 Grid::indexOf(std::size_t linearIndex) const {
  const auto nx = std::size_t(size.x);
  const auto ny = std::size_t(size.y);
  return {int(linearIndex % nx), int((linearIndex / nx) % ny), int(linearIndex / (nx * ny))};
}

glm::dmat3 Grid::indexToWorldMatrix() const {
  glm::dmat3 m = direction;
  m[0] *= spacingMm.x;
  m[1] *= spacingMm.y;
  m[2] *= spacingMm.z;
  return m;
}
glm::dmat3 Grid::worldToIndexMatrix() const {
  return glm::inverse(indexToWorldMatrix());
}
glm::dvec3 Grid::indexToWorld(const glm::dvec3& index) const {
  return originMm + indexToWorldMatrix() * index;
}
glm::dvec3 Grid::worldToIndex(const glm::dvec3& worldMm) const {
  return worldToIndexMatrix() * (worldMm - originMm);
}
glm::dvec3 Grid::worldToIndexDirection(const glm::dvec3& worldDir) const {
  return worldToIndexMatrix() * worldDir;
}

std::array<glm::dvec3, 2> Grid::worldBounds() const {
  return worldBounds(glm::dvec3(-0.5), glm::dvec3(size) - 0.5);
}

std::array<glm::dvec3, 2> Grid::worldBounds(const glm::dvec3& indexLo,
                                            const glm::dvec3& indexHi) const {
  glm::dvec3 lo(INFINITY);
  glm::dvec3 hi(-INFINITY);
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 idx((c & 1) ? indexHi.x : indexLo.x, (c & 2) ? indexHi.y : indexLo.y,
                         (c & 4) ? indexHi.z : indexLo.z);
    const glm::dvec3 w = indexToWorld(idx);
    lo = glm::min(lo, w);
    hi = glm::max(hi, w);
  }
  return {lo, hi};
}

glm::dvec3 Grid::centerMm() const {
  return indexToWorld(glm::dvec3(size - 1) * 0.5);
}

}  // namespace ablate
