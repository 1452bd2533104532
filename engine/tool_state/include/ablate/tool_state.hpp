#pragma once
// The one value that crosses the device boundary (STYLE.md habit 2). Devices produce it, the
// simulation consumes it; neither side sees the other's objects.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace ablate {

struct ToolState {
  glm::dvec3 tipMm{0.0};                       // tool tip in world mm (LPS)
  glm::dquat orientation{1.0, 0.0, 0.0, 0.0};  // rotates +z onto the tool's pointing direction
  bool energyOn = false;                       // generator delivering energy
  double powerW = 0.0;                         // requested power in W
  std::uint32_t buttons = 0;                   // raw button bits, device-specific
  double timeS = 0.0;                          // device time in s

  // The unit vector the tool points along (beam axis, needle shaft towards the tip).
  [[nodiscard]] glm::dvec3 direction() const { return orientation * glm::dvec3(0.0, 0.0, 1.0); }
  friend bool operator==(const ToolState&, const ToolState&) = default;
};

// Orientation that rotates +z onto `direction` (need not be unit length; throws
// std::invalid_argument when it is zero or not finite).
inline glm::dquat orientationFromDirection(const glm::dvec3& direction) {
  const double len = glm::length(direction);
  if (!(len > 0.0) || !std::isfinite(len)) {
    throw std::invalid_argument("direction must be a finite, non-zero vector");
  }
  const glm::dvec3 d = direction / len;
  const glm::dvec3 z(0.0, 0.0, 1.0);
  const double c = glm::dot(z, d);
  if (c > 1.0 - 1e-15) {
    return {1.0, 0.0, 0.0, 0.0};
  }
  if (c < -1.0 + 1e-15) {
    return {0.0, 1.0, 0.0, 0.0};  // half a turn about x
  }
  return glm::angleAxis(std::acos(std::clamp(c, -1.0, 1.0)), glm::normalize(glm::cross(z, d)));
}

}  // namespace ablate
