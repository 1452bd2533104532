#pragma once
// Time stepping: the device polled at k·dtS behind the safety interlock and, while energy is on,
// the beam depositing powerW·dtS into the AblationState; ablated-voxel counts kept per brick.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ablate/deposition.hpp"
#include "ablate/devices/device.hpp"
#include "ablate/devices/recording.hpp"
#include "ablate/devices/safety.hpp"
#include "ablate/needle.hpp"
#include "case.hpp"
#include "scenario.hpp"
#include "thermal.hpp"

namespace ablate::app {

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
// the safety interlock and, while energy is on, the beam deposits powerW·dtS (energy model) or
// the bioheat tier heats the tissue and its damage sets the ablated zone. `ablate run`
// and `ablate view` both advance through this class, so their states and scores agree.
// Owns the state and the device; `c` must outlive it.
class SessionStepper {
 public:
  struct Step {
    double tEndS = 0.0;  // simulation time after the step
    devices::DeviceSample sample;
    bool energyOn = false;  // energy was delivered in this step
    double depositMs = 0.0;  // deposition (energy model) or heat solve (bioheat), ms
    double requestedPowerW = 0.0;  // what the device asked for in this step
    double deliveredPowerW = 0.0;  // what reached tissue (bioheat: less after a roll-off)
    // With a `needle` key: sample.state is the constrained pose; what the track saw happen.
    std::vector<NeedleEvent> needleEvents;
    std::optional<CriticalAhead> criticalAhead;  // the planned-track warning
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
  // The bioheat tier (physics.model "bioheat"), or null under the energy model.
  [[nodiscard]] const ThermalCoupling* thermal() const { return thermal_ ? &*thermal_ : nullptr; }
  // The needle track (scenario key `needle`), or null: the device's pose drives the beam.
  [[nodiscard]] const NeedleTrack* needle() const { return needle_ ? &*needle_ : nullptr; }
  // report.json's stateHash: the energy state's; under bioheat combined with the solver's.
  [[nodiscard]] std::uint64_t stateHash() const;
  [[nodiscard]] double coverage() const;  // ablated tumour voxels / tumour voxels (0: none)
  // True for a plugged-in device: its input comes on the wall clock (ToolDevice::live).
  [[nodiscard]] bool liveDevice() const { return device_.live(); }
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
  std::optional<ThermalCoupling> thermal_;
  std::optional<NeedleTrack> needle_;
  std::size_t tumourVoxels_ = 0;
  std::vector<devices::TissueEdit> scheduled_;
  std::size_t nextScheduled_ = 0;
  std::function<void(const devices::TissueEdit&)> editSink_;
};

}  // namespace ablate::app
