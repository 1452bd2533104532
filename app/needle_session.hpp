#pragma once
// The needle in a session (scenario key `needle`): the track built from the case, the control
// scans a script or a key requests (as a bit in ToolState.buttons, so a recording holds them),
// and report.json's `needle` object. Sessions without the key use none of this.
#include <atomic>
#include <memory>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "ablate/devices/device.hpp"
#include "ablate/needle.hpp"
#include "case.hpp"
#include "scenario.hpp"

namespace ablate::app {

// The scenario's needle track on the case's CT and labels, or empty without a `needle` key.
// InputError names the scenario file and field (needle.skinLabel, score.critical[i]).
[[nodiscard]] std::optional<NeedleTrack> makeNeedleTrack(const Scenario& s, const Case& c);

// Wraps a device and sets kScanRequestBit in the buttons of one poll per requested scan: at
// the first poll at or after each time of `scansAtS`, and after each request() (the viewer's
// key, from any thread). The bit is down for one poll and up for at least one, so every
// request is a rising edge; requests falling on the same poll wait for the next free one.
class ScanRequestDevice final : public devices::ToolDevice {
 public:
  ScanRequestDevice(std::unique_ptr<devices::ToolDevice> inner, std::vector<double> scansAtS);
  devices::DeviceSample poll(double timeS) override;
  [[nodiscard]] std::string name() const override { return inner_->name(); }
  void request() { ++live_; }

 private:
  std::unique_ptr<devices::ToolDevice> inner_;
  std::vector<double> scansAtS_;
  std::size_t nextScript_ = 0;
  int pending_ = 0;
  std::atomic<int> live_{0};
  bool lastDown_ = false;
};

// report.json's `needle` object (scenarios/SCORE.md, "Needle"); points in world mm (LPS).
[[nodiscard]] nlohmann::json needleJson(const NeedleReport& r);

}  // namespace ablate::app
