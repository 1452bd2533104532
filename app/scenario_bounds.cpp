// The checks a scenario's own fields allow before any volume is read (see preflight.hpp): the
// caps on steps, frames and coordinates. Kept apart from preflight.cpp, which needs the
// session's renderer and camera, so the scenario loader links without them (the fuzz target).
#include <cmath>
#include <sstream>

#include <glm/glm.hpp>

#include "ablate/devices/scripted.hpp"
#include "preflight.hpp"

namespace ablate::app {


// Whole numbers below 1e15 in full (caps read "1048576"), others as the stream writes them.
std::string capNumber(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    return std::to_string(std::int64_t(v));
  }
  std::ostringstream os;
  os << v;
  return os.str();
}

[[noreturn]] void overCap(const Scenario& s, const std::string& path, const std::string& what,
                          double cap, const std::string& unit) {
  throw InputError(where(s, path), what + " is over the cap of " + capNumber(cap) + " " + unit +
                                       " (scenarios/README.md, \"Bounds\")");
}

namespace {

void checkPoint(const Scenario& s, const std::string& path, const std::array<double, 3>& p) {
  for (double x : p) {
    if (!(std::abs(x) <= kRunLimits.maxCoordinateMm)) {
      overCap(s, path, "a coordinate of " + capNumber(x) + " mm", kRunLimits.maxCoordinateMm, "mm");
    }
  }
}

void checkDirection(const Scenario& s, const std::string& path, const std::array<double, 3>& d) {
  if (!std::isfinite(glm::length(glm::dvec3(d[0], d[1], d[2])))) {
    throw InputError(where(s, path), "its length overflows a double: scale it down");
  }
}

// The scripted keyframes: each tip within the coordinate cap, each power within its cap (so
// powerW · dtS, a step's energy, stays finite).
void checkKeyframes(const Scenario& s) {
  if (s.device.type != DeviceType::Scripted) {
    return;
  }
  const auto keys = atField(s, "device.keyframes", [&] {
    return devices::parseKeyframes(s.device.keyframes, "device.keyframes");
  });
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const std::string at = "device.keyframes[" + std::to_string(i) + "]";
    checkPoint(s, at + ".tipMm", {keys[i].tipMm.x, keys[i].tipMm.y, keys[i].tipMm.z});
    if (keys[i].powerW > kRunLimits.maxPowerW) {
      overCap(s, at + ".powerW", capNumber(keys[i].powerW) + " W", kRunLimits.maxPowerW, "W");
    }
  }
}

void checkFrameSize(const Scenario& s, const std::string& path, std::int64_t w, std::int64_t h) {
  if (w * h > kRunLimits.maxFramePixels) {
    overCap(s, path, std::to_string(w) + " × " + std::to_string(h) + " pixels a frame",
            double(kRunLimits.maxFramePixels), "pixels");
  }
}

}  // namespace


std::int64_t checkedStepCount(const Scenario& s, const std::optional<double>& durationS) {
  const std::string field = durationS ? "--duration" : where(s, "simulation.durationS");
  const double steps = std::round(durationS.value_or(s.durationS) / s.dtS);
  if (!(steps >= 1.0)) {
    throw InputError(field, "shorter than one time step dtS");
  }
  if (steps > double(kRunLimits.maxSteps)) {
    throw InputError(field, "durationS / dtS = " + capNumber(steps) + " steps is over the cap of " +
                                std::to_string(kRunLimits.maxSteps) +
                                " steps (scenarios/README.md, \"Bounds\")");
  }
  return std::int64_t(steps);
}

void checkScenarioBounds(const Scenario& s) {
  (void)checkedStepCount(s, std::nullopt);
  const RenderSpec& r = s.render;
  checkFrameSize(s, "render.widthPx", r.widthPx, r.heightPx);
  if (r.framesAtS.size() > kRunLimits.maxFrames) {
    overCap(s, "render.framesAtS", std::to_string(r.framesAtS.size()) + " frames",
            double(kRunLimits.maxFrames), "frames");
  }
  if (r.camera.framing) {
    checkDirection(s, "render.camera.viewDir", r.camera.viewDir);
  } else {
    checkPoint(s, "render.camera.eyeMm", r.camera.eyeMm);
    checkPoint(s, "render.camera.targetMm", r.camera.targetMm);
  }
  checkDirection(s, "render.camera.up", r.camera.up);
  checkKeyframes(s);
}

}  // namespace ablate::app
