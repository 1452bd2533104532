#pragma once
// The generator's interlock, shared by every device: energy flows only while the switch is held
// and the device is alive. A device that stops reporting for longer than `staleAfterS` or
// disappears turns energy off at once (logged); once it is back, energy needs a fresh press.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ablate/devices/device.hpp"

namespace ablate::devices {

struct SafetyEvent {
  double timeS = 0.0;
  std::string message;  // "energy off: script timed out (no input for 250 ms)"
};

struct SafetyConfig {
  double staleAfterS = 0.2;  // input older than this is a dead device
};

class SafetyInterlock final : public ToolDevice {
 public:
  using Logger = std::function<void(const SafetyEvent&)>;
  explicit SafetyInterlock(std::unique_ptr<ToolDevice> inner, SafetyConfig config = {}, Logger log = {});
  // The inner sample with status Timeout when stale and energyOn only when allowed.
  DeviceSample poll(double timeS) override;
  [[nodiscard]] std::string name() const override { return inner_->name(); }
  [[nodiscard]] bool live() const override { return inner_->live(); }
  [[nodiscard]] const std::vector<SafetyEvent>& events() const { return events_; }

 private:
  void log(double timeS, std::string message);
  std::unique_ptr<ToolDevice> inner_;
  SafetyConfig config_;
  Logger logger_;
  std::vector<SafetyEvent> events_;
  bool alive_ = true;
  bool needRelease_ = false;  // after a dropout, the switch must open before energy is allowed
  bool energized_ = false;
};

}  // namespace ablate::devices
