#pragma once
// A practice case end to end: load the CT (or phantom), labels and planted lesions, build the
// tissue classes, drive the tool from its device at a fixed time step, deposit, render, score,
// and write the report and images. `ablate run`, `ablate record` and the tests share this.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ablate/deposition.hpp"
#include "ablate/devices/device.hpp"
#include "ablate/devices/recording.hpp"
#include "ablate/devices/safety.hpp"
#include "ablate/render.hpp"
#include "ablate/scoring.hpp"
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

// Ablated voxel counts kept up to date brick by brick (only bricks a step changed).
class ZoneCounter {
 public:
  ZoneCounter(const AblationState& state, const LabelVolume& labels, int tumourLabel);
  void update();
  [[nodiscard]] std::size_t tumour() const { return total_[0]; }
  [[nodiscard]] std::size_t healthy() const { return total_[1]; }

 private:
  const AblationState& st_;
  const LabelVolume& labels_;
  int tumour_;
  std::vector<std::array<std::size_t, 2>> perBrick_;
  std::array<std::size_t, 2> total_{0, 0};
  std::uint32_t seen_ = 0;
};

// One session stepped at the scenario's fixed time step: the device is polled at k·dtS behind
// the safety interlock and, while energy is on, the beam deposits powerW·dtS. `ablate run`
// and `ablate view` both advance through this class, so their states and scores agree.
// Owns the state and the device; `c` must outlive it.
class SessionStepper {
 public:
  struct Step {
    double tEndS = 0.0;  // simulation time after the step
    devices::DeviceSample sample;
    bool energyOn = false;  // energy was delivered in this step
    double depositMs = 0.0;
  };
  // `log` receives safety events ("t=1.000 s: energy off: ...").
  SessionStepper(const Scenario& s, const Case& c, std::unique_ptr<devices::ToolDevice> device,
                 int threads, std::function<void(const std::string&)> log = {});
  Step step();  // advances one dtS
  [[nodiscard]] std::int64_t stepsDone() const { return k_; }
  [[nodiscard]] double timeS() const { return double(k_) * dtS_; }
  [[nodiscard]] const AblationState& state() const { return state_; }
  [[nodiscard]] std::size_t tumourVoxels() const { return tumourVoxels_; }
  [[nodiscard]] const ZoneCounter& zone() const { return zone_; }
  [[nodiscard]] double coverage() const;  // ablated tumour voxels / tumour voxels (0: none)
  [[nodiscard]] std::string deviceName() const { return device_.name(); }
  // The beam used from the next step on (the viewer edits it live).
  void setBeam(const BeamSpec& beam) { beam_ = beam; }
  [[nodiscard]] const BeamSpec& beam() const { return beam_; }
  // A tissue's absorption and threshold, changed between steps (the viewer's tissues panel):
  // AblationState::setTissueResponse, then the zone counts follow. The edit goes to the sink
  // (a recorder) stamped with the start of the next step. Throws InputError naming the field.
  void editTissue(int tissueClass, double attenuationPerMm, double thresholdJPerMl);
  // Edits read from a recording: each is applied (and passed to the sink) before the first
  // step starting at or after its time, so a replay repeats the recorded session.
  void scheduleTissueEdits(std::vector<devices::TissueEdit> edits);
  void setTissueEditSink(std::function<void(const devices::TissueEdit&)> sink) {
    editSink_ = std::move(sink);
  }

 private:
  void applyEdit(const devices::TissueEdit& e);

  const Scenario& s_;
  AblationState state_;
  devices::SafetyInterlock device_;
  DepositionSettings ds_;
  BeamSpec beam_;
  double dtS_;
  std::int64_t k_ = 0;
  ZoneCounter zone_;
  std::size_t tumourVoxels_ = 0;
  std::vector<devices::TissueEdit> scheduled_;
  std::size_t nextScheduled_ = 0;
  std::function<void(const devices::TissueEdit&)> editSink_;
};

// The tissue edits of the recording a scenario's device replays (device.type "recording");
// none for other devices.
[[nodiscard]] std::vector<devices::TissueEdit> recordedTissueEdits(const Scenario& scenario);

// The scenario's render camera on grid `g`.
[[nodiscard]] render::Camera scenarioCamera(const Scenario& s, const Grid& g);

// The clinical score of a state, as `ablate run` reports it.
[[nodiscard]] Score scoreState(const Scenario& s, const Case& c, const AblationState& state);
// report.json's "score" object for a score.
[[nodiscard]] nlohmann::json scoreJson(const Scenario& s, const Score& score);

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
