#pragma once
// Internal to scoring: a signed Euclidean distance map on an index box, without ITK types.
#include <cstddef>
#include <memory>

#include <glm/vec3.hpp>

#include "ablate/scoring.hpp"

namespace ablate::scoring_detail {

// An inclusive index box; it may reach one voxel beyond the grid (those voxels are outside
// every mask), which gives masks touching the grid's edge a surface there.
struct IndexBox {
  glm::ivec3 lo{0};
  glm::ivec3 hi{-1};
  [[nodiscard]] bool empty() const { return hi.x < lo.x || hi.y < lo.y || hi.z < lo.z; }
  [[nodiscard]] glm::ivec3 size() const { return hi - lo + 1; }
  [[nodiscard]] bool contains(const glm::ivec3& p) const {
    return p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z;
  }
  [[nodiscard]] std::size_t linear(const glm::ivec3& p) const {
    const glm::ivec3 s = size();
    const glm::ivec3 q = p - lo;
    return std::size_t(q.x) +
           std::size_t(s.x) * (std::size_t(q.y) + std::size_t(s.y) * std::size_t(q.z));
  }
};

// φ over `box` (x fastest), in mm: + distance to the nearest mask voxel outside the mask,
// − distance to the nearest mask-surface voxel inside, 0 on the surface (see scoring.hpp).
// The mask must have at least one voxel inside `box`, and all its voxels must lie in the box
// with one voxel of margin (or the box must reach one voxel past the grid there).
struct DistanceMap {
  IndexBox box;
  std::shared_ptr<const float> valuesMm;  // box.size() voxels; keeps ITK's output buffer alive
  [[nodiscard]] float at(const glm::ivec3& p) const { return valuesMm.get()[box.linear(p)]; }
};
[[nodiscard]] DistanceMap signedDistanceMm(const Mask& mask, const IndexBox& box, int threads);

}  // namespace ablate::scoring_detail
