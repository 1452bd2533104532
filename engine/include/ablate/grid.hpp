#pragma once
// A regular 3-D grid placed in world space the way DICOM and ITK place images:
//   world = origin + direction * diag(spacing) * index        (world in mm, LPS by default)
// Index (i, j, k) is the centre of voxel i + nx*(j + ny*k); the grid covers continuous index
// coordinates [-0.5, n-0.5] on each axis.
#include <array>
#include <cstddef>
#include <cstdint>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace ablate {

struct Grid {
  glm::ivec3 size{0};
  glm::dvec3 spacingMm{1.0};
  glm::dvec3 originMm{0.0};
  glm::dmat3 direction{1.0};  // columns are the index axes' unit vectors in world space

  // Throws InputError naming `what` when size, spacing or direction are unusable.
  void validate(const char* what = "grid") const;

  [[nodiscard]] std::size_t voxelCount() const {
    return std::size_t(size.x) * std::size_t(size.y) * std::size_t(size.z);
  }
  [[nodiscard]] double voxelVolumeMm3() const { return spacingMm.x * spacingMm.y * spacingMm.z; }
  [[nodiscard]] double voxelVolumeMl() const { return voxelVolumeMm3() * 1e-3; }
  [[nodiscard]] double minSpacingMm() const;

  [[nodiscard]] std::size_t linear(int i, int j, int k) const {
    return std::size_t(i) +
           std::size_t(size.x) * (std::size_t(j) + std::size_t(size.y) * std::size_t(k));
  }
  [[nodiscard]] bool contains(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < size.x && j < size.y && k < size.z;
  }
  [[nodiscard]] glm::ivec3 indexOf(std::size_t linearIndex) const;

  // index -> world: origin + D * (spacing ∘ index)
  [[nodiscard]] glm::dmat3 indexToWorldMatrix() const;
  [[nodiscard]] glm::dmat3 worldToIndexMatrix() const;
  [[nodiscard]] glm::dvec3 indexToWorld(const glm::dvec3& index) const;
  [[nodiscard]] glm::dvec3 worldToIndex(const glm::dvec3& worldMm) const;
  // A world-space direction (per mm of travel) expressed in index units.
  [[nodiscard]] glm::dvec3 worldToIndexDirection(const glm::dvec3& worldDir) const;

  // World-space bounding box of the grid's physical extent (voxel faces, not centres).
  [[nodiscard]] std::array<glm::dvec3, 2> worldBounds() const;
  // World-space bounding box of the index-space box [indexLo, indexHi] (its eight corners).
  [[nodiscard]] std::array<glm::dvec3, 2> worldBounds(const glm::dvec3& indexLo,
                                                      const glm::dvec3& indexHi) const;
  [[nodiscard]] glm::dvec3 centerMm() const;

  friend bool operator==(const Grid&, const Grid&) = default;
};

}  // namespace ablate
