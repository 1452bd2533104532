#pragma once
// The scripted device: keyframes with linear tip and spherical orientation interpolation;
// energy and power hold the value of the last keyframe passed. It produces the ToolState stream
// a live device would, and nothing else. Also MockDevice, driven sample by sample by a test.
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "ablate/devices/device.hpp"

namespace ablate::devices {

struct Keyframe {
  double timeS = 0.0;
  glm::dvec3 tipMm{0.0};
  glm::dquat orientation{1.0, 0.0, 0.0, 0.0};
  bool energyOn = false;
  double powerW = 0.0;
};

// `keyframes` is a non-empty array of objects with exactly the keys timeS (s, strictly
// increasing), tipMm ([x,y,z] mm), one of direction ([x,y,z]) or orientation (quaternion
// [w,x,y,z]), and optionally energyOn (bool, default false) and powerW (W >= 0, default 0).
// Throws InputError naming the JSON path, e.g. "device.keyframes[3].timeS".
[[nodiscard]] std::vector<Keyframe> parseKeyframes(const nlohmann::json& keyframes, const std::string& jsonPath);

class ScriptedDevice final : public ToolDevice {
 public:
  explicit ScriptedDevice(std::vector<Keyframe> keyframes, std::string name = "script");
  // Before the first keyframe it holds the first, after the last the last (status Ok).
  DeviceSample poll(double timeS) override;
  [[nodiscard]] std::string name() const override { return name_; }

 private:
  std::vector<Keyframe> keys_;
  std::string name_;
  std::size_t segment_ = 0;
};

// A device a test drives directly: set the next sample, then poll.
class MockDevice final : public ToolDevice {
 public:
  explicit MockDevice(std::string name = "mock") : name_(std::move(name)) {}
  DeviceSample next;  // returned by poll with state.timeS set to the poll time
  DeviceSample poll(double timeS) override {
    DeviceSample s = next;
    s.state.timeS = timeS;
    return s;
  }
  [[nodiscard]] std::string name() const override { return name_; }

 private:
  std::string name_;
};

}  // namespace ablate::devices
