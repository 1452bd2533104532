// The checks a run makes before its first step (see preflight.hpp).
#include "preflight.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include <glm/glm.hpp>

#include "ablate/devices/scripted.hpp"
#include "session.hpp"

namespace ablate::app {

namespace {

// Whole numbers below 1e15 in full (caps read "1048576"), others as the stream writes them.
std::string num(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    return std::to_string(std::int64_t(v));
  }
  std::ostringstream os;
  os << v;
  return os.str();
}

[[noreturn]] void overCap(const Scenario& s, const std::string& path, const std::string& what,
                          double cap, const std::string& unit) {
  throw InputError(where(s, path), what + " is over the cap of " + num(cap) + " " + unit +
                                       " (scenarios/README.md, \"Bounds\")");
}

void checkPoint(const Scenario& s, const std::string& path, const std::array<double, 3>& p) {
  for (double x : p) {
    if (!(std::abs(x) <= kRunLimits.maxCoordinateMm)) {
      overCap(s, path, "a coordinate of " + num(x) + " mm", kRunLimits.maxCoordinateMm, "mm");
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
      overCap(s, at + ".powerW", num(keys[i].powerW) + " W", kRunLimits.maxPowerW, "W");
    }
  }
}

void checkFrameSize(const Scenario& s, const std::string& path, std::int64_t w, std::int64_t h) {
  if (w * h > kRunLimits.maxFramePixels) {
    overCap(s, path, std::to_string(w) + " × " + std::to_string(h) + " pixels a frame",
            double(kRunLimits.maxFramePixels), "pixels");
  }
}

// The rays a beam casts each step, counted before any is made: the ray count, or the
// aperture's area over the ray spacing squared (the spacing resolved against the grid).
double raysPerStep(const BeamSpec& b, double spacingMm, bool& counted) {
  double radiusMm = 0.0;
  bool square = false;
  if (const auto* p = std::get_if<ParallelBeam>(&b.shape)) {
    radiusMm = p->radiusMm;
    square = p->aperture == ApertureShape::Square;
  } else if (const auto* c = std::get_if<ConeBeam>(&b.shape)) {
    radiusMm = c->radiusMm;
  } else if (const auto* f = std::get_if<FocusedBeam>(&b.shape)) {
    radiusMm = f->radiusMm;
  }
  counted = radiusMm == 0.0;  // a point source: needle or cone from its apex
  if (counted) {
    return double(b.rays);
  }
  const double across = radiusMm / spacingMm;
  return square ? 4.0 * across * across : std::numbers::pi * across * across;
}

}  // namespace

std::int64_t checkedStepCount(const Scenario& s, const std::optional<double>& durationS) {
  const std::string field = durationS ? "--duration" : where(s, "simulation.durationS");
  const double steps = std::round(durationS.value_or(s.durationS) / s.dtS);
  if (!(steps >= 1.0)) {
    throw InputError(field, "shorter than one time step dtS");
  }
  if (steps > double(kRunLimits.maxSteps)) {
    throw InputError(field, "durationS / dtS = " + num(steps) + " steps is over the cap of " +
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

void preflightRun(const Scenario& s, const Case& c, const RunOverrides& o) {
  const Grid& g = c.ct.grid();
  const std::int64_t voxels = std::int64_t(g.size.x) * g.size.y * g.size.z;
  if (voxels > kRunLimits.maxVoxels) {
    overCap(s, s.volume.path ? "volume.path" : "volume.sizeVoxels",
            std::to_string(g.size.x) + " × " + std::to_string(g.size.y) + " × " +
                std::to_string(g.size.z) + " voxels",
            double(kRunLimits.maxVoxels), "voxels");
  }
  (void)checkedStepCount(s, o.durationS);
  if (o.renderSizePx) {
    if (std::int64_t(*o.renderSizePx) * *o.renderSizePx > kRunLimits.maxFramePixels) {
      throw InputError("--render-size", std::to_string(*o.renderSizePx) + "² pixels a frame is "
                                        "over the cap of " +
                                            std::to_string(kRunLimits.maxFramePixels) + " pixels");
    }
  }
  const double minStepMm = kRunLimits.minStepFraction * g.minSpacingMm();
  if (s.deposition.stepMm > 0.0 && s.deposition.stepMm < minStepMm) {
    throw InputError(where(s, "beam.stepMm"),
                     num(s.deposition.stepMm) + " mm is below the cap of " + num(minStepMm) +
                         " mm (1/1000 of the smallest voxel spacing, " + num(g.minSpacingMm()) +
                         " mm): the steps along each ray would not end");
  }
  const double spacingMm = s.beam.raySpacingMm > 0.0 ? s.beam.raySpacingMm : 0.5 * g.minSpacingMm();
  bool counted = false;
  const double rays = raysPerStep(s.beam, spacingMm, counted);
  if (rays > kRunLimits.maxRaysPerStep) {
    overCap(s, counted ? "beam.rays" : "beam.raySpacingMm",
            "about " + num(rays) + " rays a step (aperture over raySpacingMm " + num(spacingMm) +
                " mm)",
            kRunLimits.maxRaysPerStep, "rays");
  }
  // The camera as the renderer will build it (render.camera errors are named as written).
  try {
    (void)scenarioCamera(s, g);
  } catch (const InputError& e) {
    throw InputError(where(s, "render." + e.where()), e.problem());
  }
}

}  // namespace ablate::app
