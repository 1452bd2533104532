#pragma once
// A practice case end to end: load the CT (or phantom), labels and planted lesions, build the
// tissue classes, drive the tool from its device at a fixed time step, deposit, render, score,
// and write the report and images. `ablate run`, `ablate record` and the tests share this.
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "ablate/devices/device.hpp"
#include "ablate/tissue.hpp"
#include "scenario.hpp"

namespace ablate::app {

struct Case {
  HuVolume ct;
  LabelVolume labels;
  std::map<int, std::string> labelNames;  // value -> name
  TissueRules rules;
  ClassVolume classes;
  int tumourLabel = 0;  // 0: no tumour scored
  int tumourClass = -1;
  std::map<std::string, int> criticalLabels;  // name -> value
};

// Loads everything a run needs; InputError names the scenario file and field on bad input.
[[nodiscard]] Case loadCase(const Scenario& scenario);
// The tissue rules for the given labels (preset, then the scenario's own rules).
[[nodiscard]] TissueRules buildTissueRules(const Scenario& scenario,
                                           const std::map<int, std::string>& labelNames);
// The device a scenario names, behind nothing (no safety wrapper).
[[nodiscard]] std::unique_ptr<devices::ToolDevice> makeDevice(const Scenario& scenario);
// A live HID device (device.type "hid"): device.path, or the first pen, 6-DOF or pedal found.
[[nodiscard]] std::unique_ptr<devices::ToolDevice> makeHidDevice(const Scenario& scenario);

struct RunOptions {
  std::filesystem::path outDir = "out";
  int threads = 1;
  bool progress = false;                          // progress bar on stderr
  bool writeOutputs = true;                       // report, volumes, images, timeline
  std::optional<double> durationS;                // overrides simulation.durationS
  std::optional<int> renderSizePx;                // overrides render.widthPx/heightPx
  std::optional<std::filesystem::path> recordTo;  // record the device stream (JSON Lines)
  std::unique_ptr<devices::ToolDevice> device;    // overrides the scenario's device
  std::function<void(const std::string&)> log;    // safety events and notes
};

struct RunResult {
  nlohmann::json report;
  std::string summary;  // readable lines for the terminal
};

[[nodiscard]] RunResult runScenario(const Scenario& scenario, RunOptions options);

// Hex digest of an energy volume's bytes as reported in report.json's stateHash.
[[nodiscard]] std::string hexHash(std::uint64_t h);

}  // namespace ablate::app
