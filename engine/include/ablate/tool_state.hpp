#pragma once
// The one value that crosses the device boundary (STYLE.md habit 2). Devices produce it, the
// simulation consumes it; neither side sees the other's objects.
#include <cstdint>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace ablate {

struct ToolState {
  glm::dvec3 tipMm{0.0};                      // tool tip in world mm (LPS)
  glm::dquat orientation{1.0, 0.0, 0.0, 0.0};  // rotates +z onto the tool's pointing direction
  bool energyOn = false;                      // generator delivering energy
  double powerW = 0.0;                        // requested power in W
  std::uint32_t buttons = 0;                  // raw button bits, device-specific
  double timeS = 0.0;                         // device time in s

  // The unit vector the tool points along (beam axis, needle shaft towards the tip).
  [[nodiscard]] glm::dvec3 direction() const { return orientation * glm::dvec3(0.0, 0.0, 1.0); }
  friend bool operator==(const ToolState&, const ToolState&) = default;
};

// Orientation that rotates +z onto `direction` (need not be unit length, must not be zero).
glm::dquat orientationFromDirection(const glm::dvec3& direction);

}  // namespace ablate
