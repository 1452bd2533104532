#include "session.hpp"

#include <algorithm>
#include <cmath>
#include <variant>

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

render::Camera focusCamera(const render::Camera& camera, const render::Cutaway& box,
                           const Grid& g) {
  const auto [lo, hi] = g.worldBounds(box.boxLo, box.boxHi);
  const glm::dvec3 centre = 0.5 * (lo + hi);
  const double radiusMm = kFocusContext * 0.5 * glm::length(hi - lo);
  const glm::dvec3 dir = glm::normalize(camera.targetMm - camera.eyeMm);
  render::Camera focus = camera;
  focus.targetMm = centre;
  if (camera.projection == render::Projection::Perspective) {
    focus.eyeMm = centre - dir * (radiusMm / std::sin(0.5 * glm::radians(camera.fovDeg)));
  } else {
    focus.eyeMm = centre - dir * glm::length(camera.targetMm - camera.eyeMm);
    focus.heightMm = 2.0 * radiusMm;
  }
  return focus;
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
  if (const auto* needle = std::get_if<NeedleBeam>(&s_.beam.shape)) {
    o.activeTipMm = needle->tipLengthMm;
    o.beamLengthMm = 0.0;  // a needle heats around its tip: no beam ahead of it
  }
  return o;
}

namespace {

// How the cut-away is fitted to the scene.
struct CutawayPolicy {
  double boxPadMm = 2.0;           // beyond the margin around tumour and zone
  double boxAroundTipMm = 15.0;    // half side of the box with no tumour and no zone
  double minAxisOffViewSin = 0.3;  // below: the axis runs along the line of sight
};

// Grows the voxel box [lo, hi] to hold voxel (x, y, z).
void grow(glm::ivec3& lo, glm::ivec3& hi, int x, int y, int z) {
  lo = glm::min(lo, glm::ivec3(x, y, z));
  hi = glm::max(hi, glm::ivec3(x, y, z));
}

// The voxel box of the ablated voxels (only bricks that deposition has touched can hold one).
void growByZone(const AblationState& st, glm::ivec3& lo, glm::ivec3& hi) {
  const glm::ivec3 n = st.grid().size;
  const glm::ivec3 nb = st.brickCounts();
  const int b = 1 << AblationState::kBrickLog2;
  const std::vector<std::uint32_t>& version = st.brickVersion();
  for (int bz = 0; bz < nb.z; ++bz) {
    for (int by = 0; by < nb.y; ++by) {
      for (int bx = 0; bx < nb.x; ++bx) {
        const std::size_t brick =
            std::size_t(bx) +
            std::size_t(nb.x) * (std::size_t(by) + std::size_t(nb.y) * std::size_t(bz));
        if (version[brick] == 0) {
          continue;
        }
        for (int z = bz * b; z < std::min(n.z, (bz + 1) * b); ++z) {
          for (int y = by * b; y < std::min(n.y, (by + 1) * b); ++y) {
            for (int x = bx * b; x < std::min(n.x, (bx + 1) * b); ++x) {
              if (st.ablated(st.grid().linear(x, y, z))) {
                grow(lo, hi, x, y, z);
              }
            }
          }
        }
      }
    }
  }
}

}  // namespace

render::CutawayKind Session::cutawayKind() const {
  switch (s_.render.cutaway) {
    case CutawayChoice::Plane:
      return render::CutawayKind::Plane;
    case CutawayChoice::Box:
      return render::CutawayKind::Box;
    case CutawayChoice::None:
      return render::CutawayKind::None;
    case CutawayChoice::Auto:
      break;
  }
  const bool interior = std::holds_alternative<NeedleBeam>(s_.beam.shape) ||
                        std::holds_alternative<FocusedBeam>(s_.beam.shape);
  return interior ? render::CutawayKind::Box : render::CutawayKind::None;
}

render::Cutaway Session::cutaway(const render::Camera& camera,
                                 const std::optional<ToolState>& pose) const {
  const CutawayPolicy policy;
  render::Cutaway cut;
  cut.kind = cutawayKind();
  if (cut.kind == render::CutawayKind::None) {
    return cut;
  }
  const Grid& g = c_.ct.grid();
  if (!tumourBox_) {
    glm::ivec3 lo(g.size), hi(-1);
    if (c_.tumourLabel > 0) {
      for (int z = 0; z < g.size.z; ++z) {
        for (int y = 0; y < g.size.y; ++y) {
          for (int x = 0; x < g.size.x; ++x) {
            if (c_.labels[g.linear(x, y, z)] == c_.tumourLabel) {
              grow(lo, hi, x, y, z);
            }
          }
        }
      }
    }
    tumourBox_.emplace(lo, hi);
  }
  glm::ivec3 lo = tumourBox_->first, hi = tumourBox_->second;
  growByZone(state(), lo, hi);
  double padMm = s_.score.marginMm + policy.boxPadMm;
  if (lo.x > hi.x) {  // no tumour, nothing ablated: around the tip
    if (!pose) {
      cut.kind = render::CutawayKind::None;
      return cut;
    }
    lo = hi = glm::ivec3(glm::round(g.worldToIndex(pose->tipMm)));
    padMm = policy.boxAroundTipMm;
  }
  const glm::dvec3 pad = padMm / g.spacingMm;
  cut.boxLo = glm::max(glm::dvec3(lo) - pad, glm::dvec3(-1.0));
  cut.boxHi = glm::min(glm::dvec3(hi) + pad, glm::dvec3(g.size));
  if (cut.kind == render::CutawayKind::Plane) {
    cut.pointMm = g.indexToWorld(0.5 * (cut.boxLo + cut.boxHi));
    faceCamera(cut, camera, pose);
  }
  return cut;
}

void faceCamera(render::Cutaway& cut, const render::Camera& camera,
                const std::optional<ToolState>& pose) {
  const CutawayPolicy policy;
  glm::dvec3 n = -glm::normalize(camera.targetMm - camera.eyeMm);  // towards the camera
  if (pose) {
    cut.pointMm = pose->tipMm;
    const glm::dvec3 a = glm::normalize(pose->direction());
    const glm::dvec3 across = n - glm::dot(n, a) * a;
    if (glm::length(across) >= policy.minAxisOffViewSin) {
      n = glm::normalize(across);
    }
  }
  cut.normal = n;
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
