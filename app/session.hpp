#pragma once
// A practice session, set up once from a scenario and shared by `ablate run` (runScenario,
// below) and `ablate view` (viewer::LiveSession): the case (CT or phantom, labels, lesions,
// tissues), the device behind the safety interlock (recorded or replayed), the AblationState
// stepped at the scenario's fixed time step, and the renderer settings the scenario asks for.
// Both commands start from the same Session, so their states, scores and images agree.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ablate/devices/device.hpp"
#include "ablate/render.hpp"
#include "ablate/slice.hpp"
#include "case.hpp"
#include "report.hpp"
#include "scenario.hpp"
#include "stepper.hpp"

namespace ablate::app {

class ScanRequestDevice;

// The device a scenario names, behind nothing (no safety wrapper).
[[nodiscard]] std::unique_ptr<devices::ToolDevice> makeDevice(const Scenario& scenario);
// A live HID device (device.type "hid"): device.path, or the first pen, 6-DOF or pedal found.
[[nodiscard]] std::unique_ptr<devices::ToolDevice> makeHidDevice(const Scenario& scenario);

// The scenario's render camera on grid `g`.
[[nodiscard]] render::Camera scenarioCamera(const Scenario& s, const Grid& g);
// `camera` moved in along its own direction onto a cut-away box (index space of `g`): the
// box's bounding sphere grown by kFocusContext fills the view, so the tumour, the zone and the
// tool fill it with some anatomy around them (focus_frame.png, the viewer's F key).
inline constexpr double kFocusContext = 1.6;
[[nodiscard]] render::Camera focusCamera(const render::Camera& camera, const render::Cutaway& box,
                                         const Grid& g);
// The transfer function render.transfer names.
[[nodiscard]] render::TransferFunction scenarioTransfer(const Scenario& s);

// Turns a plane cut-away to face `camera`: through the tool's axis at `pose` (its tip) where
// known and not along the line of sight, else through the plane's point facing the camera.
void faceCamera(render::Cutaway& cut, const render::Camera& camera,
                const std::optional<ToolState>& pose);

struct SessionOptions {
  int threads = 1;                                // deposition threads (results do not depend on it)
  std::optional<double> durationS;                // overrides simulation.durationS
  std::optional<int> renderSizePx;                // the frame size a run will ask for (checked)
  bool openHid = true;                            // false (validate): a hid device is not opened
  std::unique_ptr<devices::ToolDevice> device;    // overrides the scenario's device and `replay`
  std::optional<std::filesystem::path> replay;    // a recording replayed instead, with its edits
  std::optional<std::filesystem::path> recordTo;  // records the device stream and tissue edits
  std::function<void(const std::string&)> log;    // each safety event as it happens
};

// `scenario` must outlive the session. Not copyable or movable: the stepper refers to the case.
class Session {
 public:
  // Loads the case and opens the device; InputError names the scenario file and field.
  Session(const Scenario& scenario, SessionOptions options);
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  [[nodiscard]] const Scenario& scenario() const { return s_; }
  [[nodiscard]] const Case& scenarioCase() const { return c_; }
  [[nodiscard]] SessionStepper& stepper() { return *stepper_; }
  [[nodiscard]] const SessionStepper& stepper() const { return *stepper_; }
  [[nodiscard]] const AblationState& state() const { return stepper_->state(); }
  [[nodiscard]] std::int64_t stepsTotal() const { return steps_; }  // of dtS each
  [[nodiscard]] double endS() const { return double(steps_) * s_.dtS; }
  // Requests a control scan at the next step (the viewer's key); false when the session has
  // no `needle` key or replays a recording (whose scans are in the stream). Any thread.
  bool requestScan();
  // Safety events so far ("t=1.000 s: energy off: ..."), written by the thread that steps.
  [[nodiscard]] const std::vector<std::string>& events() const { return events_; }

  // The renderer as the scenario sets it up (render.*), at the given frame size.
  [[nodiscard]] render::RenderSettings renderSettings(int widthPx, int heightPx) const;
  // The tumour tinted, an RF needle's active tip marked.
  [[nodiscard]] render::Overlays overlays() const;
  // render.cutaway resolved for this scene. "auto": a box for interior tools (an RF needle, a
  // focused beam's focus), whose zone lies inside the anatomy; none for the surface beams of
  // the paper's own scenes (parallel, cone), whose ablation the paper's rendering shows.
  [[nodiscard]] render::CutawayKind cutawayKind() const;
  // The cut-away for the current state seen by `camera`, the tool at `pose` where known.
  // Box: the voxels of the tumour and the ablated zone, grown by the margin and CutawayPolicy's
  // pad. Plane: through the tool's axis, facing the camera (through the tumour's centre, facing
  // the camera, where the pose is not known or the axis runs along the line of sight).
  [[nodiscard]] render::Cutaway cutaway(const render::Camera& camera,
                                        const std::optional<ToolState>& pose) const;
  // The three slice views through `tipMm` (axial, coronal, sagittal) on the current state,
  // with the tumour and its margin shell outlined. Not thread-safe (the margin is made once).
  [[nodiscard]] std::array<render::Image, 3> slices(const glm::dvec3& tipMm) const;
  // Tumour ∪ its margin shell (score.marginMm), one byte a voxel; empty without a tumour.
  // Made on first use; not thread-safe.
  [[nodiscard]] const std::vector<std::uint8_t>& marginVoxels() const;

 private:
  const Scenario& s_;
  Case c_;
  std::int64_t steps_ = 0;
  std::vector<std::string> events_;
  ScanRequestDevice* scans_ = nullptr;  // inside the stepper's device chain, or null
  std::optional<SessionStepper> stepper_;
  mutable std::optional<std::vector<std::uint8_t>> margin_;  // tumour ∪ margin shell
  // The tumour's voxel index box (lo, hi); lo > hi: no tumour voxels. Made on first use.
  mutable std::optional<std::pair<glm::ivec3, glm::ivec3>> tumourBox_;
};

// `ablate run`: a Session stepped to its end, with frames, timeline and report written.
struct RunOptions {
  std::filesystem::path outDir = "out";
  int threads = 1;
  bool progress = false;                          // progress bar on stderr
  bool writeOutputs = true;                       // report, volumes, images, timeline
  std::optional<double> durationS;                // overrides simulation.durationS
  std::optional<int> renderSizePx;                // overrides render.widthPx/heightPx
  std::optional<std::filesystem::path> recordTo;  // record the device stream (JSON Lines)
  std::string recordOption = "--record";          // names recordTo in errors
  std::unique_ptr<devices::ToolDevice> device;    // overrides the scenario's device
  std::function<void(const std::string&)> log;    // safety events and notes
};

struct RunResult {
  nlohmann::json report;
  std::string summary;  // readable lines for the terminal
};

[[nodiscard]] RunResult runScenario(const Scenario& scenario, RunOptions options);

}  // namespace ablate::app
