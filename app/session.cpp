#include "session.hpp"

#include <cmath>

#include <glm/glm.hpp>

#include "ablate/devices/recording.hpp"
#include "ablate/devices/scripted.hpp"
#include "ablate/scoring.hpp"
#include "needle_session.hpp"
#include "preflight.hpp"

namespace ablate::app {
namespace fs = std::filesystem;

std::unique_ptr<devices::ToolDevice> makeDevice(const Scenario& s) {
  switch (s.device.type) {
    case DeviceType::Scripted: {
      auto keys = atField(s, "device.keyframes", [&] {
        return devices::parseKeyframes(s.device.keyframes, "device.keyframes");
      });
      if (s.space == Space::RAS) {
        const glm::dquat flip(0.0, 0.0, 0.0, 1.0);  // half a turn about z: RAS <-> LPS
        for (auto& k : keys) {
          k.tipMm = {-k.tipMm.x, -k.tipMm.y, k.tipMm.z};
          k.orientation = flip * k.orientation;
        }
      }
      return std::make_unique<devices::ScriptedDevice>(std::move(keys));
    }
    case DeviceType::Recording:
      return std::make_unique<devices::ReplayDevice>(
          atField(s, "device.path", [&] { return devices::readRecording(s.device.path); }));
    case DeviceType::Hid:
      break;
  }
  return makeHidDevice(s);
}

render::Camera scenarioCamera(const Scenario& s, const Grid& g) {
  const CameraSpec& c = s.render.camera;
  if (c.framing) {
    return render::Camera::framing(g, s.toWorld(c.viewDir), s.toWorld(c.up), c.fovDeg);
  }
  if (c.projection == render::Projection::Orthographic) {
    return render::Camera::orthographic(s.toWorld(c.eyeMm), s.toWorld(c.targetMm), s.toWorld(c.up),
                                        c.heightMm);
  }
  return render::Camera::lookAt(s.toWorld(c.eyeMm), s.toWorld(c.targetMm), s.toWorld(c.up),
                                c.fovDeg);
}

render::TransferFunction scenarioTransfer(const Scenario& s) {
  switch (s.render.transfer) {
    case TransferPreset::Opaque:
      return render::TransferFunction::opaqueSurface();
    case TransferPreset::SemiTransparent:
      break;
  }
  return render::TransferFunction::semiTransparent();
}

namespace {

// A device that is never opened: `ablate validate` checks a hid scenario without the tool.
class UnopenedDevice final : public devices::ToolDevice {
 public:
  devices::DeviceSample poll(double timeS) override {
    devices::DeviceSample d;
    d.status = devices::DeviceStatus::Ended;
    d.state.timeS = timeS;
    return d;
  }
  [[nodiscard]] std::string name() const override { return "hid (not opened)"; }
};

// The case's checks before anything else is allocated for the run (preflight.hpp).
std::int64_t preflight(const Scenario& s, const Case& c, const SessionOptions& o) {
  preflightRun(s, c, {o.durationS, o.renderSizePx});
  return checkedStepCount(s, o.durationS);
}

// The session's device: the override, a replayed recording, or the scenario's own; then the
// recorder around it. `edits` receives the tissue edits a replayed recording holds.
// With a `needle` key a device that is not a replay gets the scan requests (scansAtS, the
// viewer's key) as a button bit, inside the recorder, so a recording holds them.
std::unique_ptr<devices::ToolDevice> openDevice(const Scenario& s, SessionOptions& o,
                                                std::vector<devices::TissueEdit>& edits,
                                                devices::RecordingDevice*& recorder,
                                                ScanRequestDevice*& scans) {
  std::unique_ptr<devices::ToolDevice> dev;
  if (o.device) {
    dev = std::move(o.device);
  } else {
    std::optional<devices::Recording> rec;
    if (o.replay) {
      rec = devices::readRecording(*o.replay);
    } else if (s.device.type == DeviceType::Recording) {
      rec = atField(s, "device.path", [&] { return devices::readRecording(s.device.path); });
    }
    if (rec) {
      edits = rec->tissueEdits;  // a replay repeats the recorded tissue edits
      dev = std::make_unique<devices::ReplayDevice>(std::move(*rec));
    } else if (s.device.type == DeviceType::Hid && !o.openHid) {
      dev = std::make_unique<UnopenedDevice>();
    } else {
      dev = makeDevice(s);
    }
  }
  const bool replayed = o.replay.has_value() ||
                        (!o.device && s.device.type == DeviceType::Recording);
  if (s.needle && !replayed) {
    auto wrapped = std::make_unique<ScanRequestDevice>(std::move(dev), s.needle->scansAtS);
    scans = wrapped.get();  // owned by the stepper with the device it wraps
    dev = std::move(wrapped);
  }
  if (o.recordTo) {
    if (o.recordTo->has_parent_path()) {
      fs::create_directories(o.recordTo->parent_path());
    }
    auto wrapped = std::make_unique<devices::RecordingDevice>(std::move(dev), *o.recordTo);
    recorder = wrapped.get();  // owned by the stepper with the device it wraps
    dev = std::move(wrapped);
  }
  return dev;
}

}  // namespace

Session::Session(const Scenario& scenario, SessionOptions o)
    : s_(scenario), c_(loadCase(scenario)), steps_(preflight(scenario, c_, o)) {
  std::vector<devices::TissueEdit> edits;
  devices::RecordingDevice* recorder = nullptr;
  std::unique_ptr<devices::ToolDevice> dev = openDevice(s_, o, edits, recorder, scans_);
  stepper_.emplace(s_, c_, std::move(dev), o.threads,
                   [this, log = std::move(o.log)](const std::string& m) {
                     events_.push_back(m);
                     if (log) {
                       log(m);
                     }
                   });
  stepper_->scheduleTissueEdits(std::move(edits));
  if (recorder != nullptr) {
    stepper_->setTissueEditSink([recorder](const devices::TissueEdit& e) { recorder->record(e); });
  }
}

bool Session::requestScan() {
  if (scans_ == nullptr) {
    return false;
  }
  scans_->request();
  return true;
}

render::RenderSettings Session::renderSettings(int widthPx, int heightPx) const {
  render::RenderSettings r;
  r.widthPx = widthPx;
  r.heightPx = heightPx;
  r.gradientMix = s_.render.gradientMix;
  r.charring = s_.render.charring;
  return r;
}

render::Overlays Session::overlays() const {
  render::Overlays o;
  o.tumourClass = c_.tumourClass;
  return o;
}

const std::vector<std::uint8_t>& Session::marginVoxels() const {
  if (!margin_) {
    margin_.emplace();
    if (c_.tumourLabel > 0) {
      const Mask tumour = labelMask(c_.labels, std::uint8_t(c_.tumourLabel));
      const Mask shell = marginShell(tumour, s_.score.marginMm);
      margin_->resize(shell.size());
      for (std::size_t i = 0; i < margin_->size(); ++i) {
        (*margin_)[i] = (shell[i] != 0 || tumour[i] != 0) ? 1 : 0;
      }
    }
  }
  return *margin_;
}

std::array<render::Image, 3> Session::slices(const glm::dvec3& tipMm) const {
  const std::vector<std::uint8_t>& margin = marginVoxels();
  std::array<render::Image, 3> out;
  const std::array<render::SliceAxis, 3> axes = {
      render::SliceAxis::Axial, render::SliceAxis::Coronal, render::SliceAxis::Sagittal};
  for (std::size_t a = 0; a < axes.size(); ++a) {
    render::SliceSettings ss;
    ss.axis = axes[a];
    ss.throughMm = tipMm;
    ss.windowHu = s_.render.windowHu;
    ss.levelHu = s_.render.levelHu;
    ss.tumourClass = c_.tumourClass;
    out[a] = render::renderSlice(c_.ct, state(), ss, margin.empty() ? nullptr : &margin);
  }
  return out;
}

}  // namespace ablate::app
