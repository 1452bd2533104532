#pragma once
// The bricks a ray crosses, in order (Amanatides–Woo over the 8³ bricks of the grid), for
// empty-space skipping: the ray march takes or skips a brick's samples as a whole.
#include <cstddef>
#include <limits>
#include <optional>

#include <glm/common.hpp>
#include <glm/vec3.hpp>

#include "ablate/deposition.hpp"

namespace ablate::render::detail {

// One brick's part of the ray: the samples with t below tExit (and not before the previous
// segment's) lie in the brick, up to the rounding its one-voxel halo covers.
struct BrickSegment {
  std::size_t brick = 0;  // bx + nbx·(by + nby·bz)
  double tExit = 0.0;     // ray parameter where the ray leaves the brick (at most the limit)
};

// Walks p(t) = origin + t·dir (index space, dir in index units per ray unit) from tEnter
// through `bricks` bricks per axis; segments end no later than tLimit.
class BrickWalker {
 public:
  static constexpr int kBrick = 1 << AblationState::kBrickLog2;

  BrickWalker(const glm::dvec3& origin, const glm::dvec3& dir, double tEnter, double tLimit,
              const glm::ivec3& bricks, const glm::dvec3& boxHi)
      : bricks_(bricks), tLimit_(tLimit) {
    const glm::dvec3 pIn = glm::clamp(origin + tEnter * dir, glm::dvec3(0.0), boxHi);
    b_ =
        glm::ivec3(int(pIn.x) >> AblationState::kBrickLog2, int(pIn.y) >> AblationState::kBrickLog2,
                   int(pIn.z) >> AblationState::kBrickLog2);
    for (int a = 0; a < 3; ++a) {
      if (dir[a] > 1e-12) {
        step_[a] = 1;
        tMax_[a] = (double((b_[a] + 1) * kBrick) - origin[a]) / dir[a];
        tDelta_[a] = double(kBrick) / dir[a];
      } else if (dir[a] < -1e-12) {
        step_[a] = -1;
        tMax_[a] = (double(b_[a] * kBrick) - origin[a]) / dir[a];
        tDelta_[a] = -double(kBrick) / dir[a];
      }
    }
  }

  // The brick the ray is in and where it leaves it; nothing once the ray has left the grid.
  [[nodiscard]] std::optional<BrickSegment> next() {
    if (done_) {
      return std::nullopt;
    }
    const int axis = tMax_.x < tMax_.y ? (tMax_.x < tMax_.z ? 0 : 2) : (tMax_.y < tMax_.z ? 1 : 2);
    const BrickSegment seg{
        std::size_t(b_.x) + std::size_t(bricks_.x) *
                                (std::size_t(b_.y) + std::size_t(bricks_.y) * std::size_t(b_.z)),
        std::min(tMax_[axis], tLimit_)};
    b_[axis] += step_[axis];
    if (b_[axis] < 0 || b_[axis] >= bricks_[axis]) {
      done_ = true;
    } else {
      tMax_[axis] += tDelta_[axis];
    }
    return seg;
  }

 private:
  glm::ivec3 bricks_;
  double tLimit_;
  glm::ivec3 b_{0};
  glm::ivec3 step_{0};
  glm::dvec3 tMax_{std::numeric_limits<double>::max()};
  glm::dvec3 tDelta_{std::numeric_limits<double>::max()};
  bool done_ = false;
};

}  // namespace ablate::render::detail
