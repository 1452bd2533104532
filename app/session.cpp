#include "session.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include <glm/glm.hpp>

#include "ablate/deposition.hpp"
#include "ablate/devices/recording.hpp"
#include "ablate/devices/safety.hpp"
#include "ablate/devices/scripted.hpp"
#include "ablate/images.hpp"
#include "ablate/io.hpp"
#include "ablate/lesion.hpp"
#include "ablate/phantoms.hpp"
#include "ablate/render.hpp"
#include "ablate/scoring.hpp"
#include "ablate/slice.hpp"
#include "plot.hpp"

namespace ablate::app {
namespace fs = std::filesystem;
using nlohmann::json;

std::string hexHash(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {

std::string where(const Scenario& s, const std::string& path) {
  return s.file.string() + ": " + path;
}

// Rethrows an error from a library call as the scenario field it came from.
template <class F>
auto atField(const Scenario& s, const std::string& path, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const InputError& e) {
    throw InputError(where(s, path), e.what());
  }
}

phantoms::Phantom makePhantom(const VolumeSource& v) {
  if (v.phantom == "layered-sphere") {
    return phantoms::layeredSphere(v.sizeVoxels > 0 ? v.sizeVoxels : 64, 4,
                                   v.spacingMm > 0 ? v.spacingMm : 1.0);
  }
  if (v.phantom == "hard-cube") {
    return phantoms::hardCubeInSoftCube(v.sizeVoxels > 0 ? v.sizeVoxels : 64,
                                        v.spacingMm > 0 ? v.spacingMm : 1.0);
  }
  if (v.phantom == "liver") {
    phantoms::LiverPhantomSpec spec;
    if (v.sizeVoxels > 0) {
      spec.sizeVoxels = v.sizeVoxels;
    }
    if (v.spacingMm > 0) {
      spec.spacingMm = v.spacingMm;
    }
    return phantoms::liverPhantom(spec);
  }
  return phantoms::slab(v.sizeVoxels > 0 ? v.sizeVoxels : 64, 50.0, 0,
                        v.spacingMm > 0 ? v.spacingMm : 1.0);
}

int labelValue(const std::map<int, std::string>& names, const std::string& name) {
  for (const auto& [v, n] : names) {
    if (n == name) {
      return v;
    }
  }
  return 0;
}

std::string labelList(const std::map<int, std::string>& names) {
  std::string s;
  for (const auto& [v, n] : names) {
    s += (s.empty() ? "" : ", ") + n + " (" + std::to_string(v) + ")";
  }
  return s.empty() ? "none" : s;
}

}  // namespace

TissueRules buildTissueRules(const Scenario& s, const std::map<int, std::string>& labelNames) {
  std::vector<TissueRule> rules;
  std::vector<bool> fromPreset;
  if (!s.preset.empty()) {
    for (auto& r : readPreset(presetPath(s.preset))) {
      rules.push_back(r);
      fromPreset.push_back(true);
    }
  }
  for (const TissueRule& r : s.rules) {
    bool replaced = false;
    for (std::size_t i = 0; i < rules.size(); ++i) {
      if (rules[i].name == r.name && rules[i].label == r.label &&
          rules[i].huRange.has_value() == r.huRange.has_value()) {
        rules[i] = r;
        fromPreset[i] = false;
        replaced = true;
      }
    }
    if (!replaced) {
      rules.push_back(r);
      fromPreset.push_back(false);
    }
  }
  TissueRules out;
  std::map<std::string, int> classOf;
  auto classFor = [&](const TissueRule& r) {
    if (auto it = classOf.find(r.name); it != classOf.end()) {
      out.table.tissues[std::size_t(it->second)] = r.tissue;  // the later definition wins
      return it->second;
    }
    const int c = int(out.table.tissues.size());
    if (c > 255) {
      throw InputError(where(s, r.jsonPath), "more than 256 tissues");
    }
    out.table.tissues.push_back(r.tissue);
    classOf[r.name] = c;
    return c;
  };
  for (std::size_t i = 0; i < rules.size(); ++i) {
    const TissueRule& r = rules[i];
    const int c = classFor(r);
    if (r.huRange) {
      out.huRules.push_back({(*r.huRange)[0], (*r.huRange)[1], c});
    }
    if (r.label) {
      const int v = labelValue(labelNames, *r.label);
      if (v == 0) {
        if (fromPreset[i]) {
          continue;  // a preset's rule for a structure this case lacks
        }
        throw InputError(
            where(s, r.jsonPath + ".label"),
            "no label named \"" + *r.label + "\" (labels: " + labelList(labelNames) + ")");
      }
      out.labelRules[v] = c;
    }
  }
  atField(s, "tissues", [&] {
    out.validate("tissues");
    return 0;
  });
  return out;
}

Case loadCase(const Scenario& s) {
  Case c;
  if (s.volume.path) {
    c.ct = atField(s, "volume.path", [&] {
      io::CtReadOptions opt;
      opt.seriesUid = s.volume.seriesUid;
      return io::readCt(*s.volume.path, opt);
    });
    c.labels = LabelVolume(c.ct.grid(), std::uint8_t{0});
  } else {
    phantoms::Phantom p = atField(s, "volume", [&] { return makePhantom(s.volume); });
    c.ct = std::move(p.hu);
    c.labels = std::move(p.labels);
    c.labelNames = std::move(p.labelNames);
  }
  if (s.labels) {
    io::LabelMap m =
        atField(s, "labels.path", [&] { return io::readLabels(s.labels->path, c.ct.grid()); });
    c.labels = std::move(m.labels);
    for (const auto& [v, n] : m.names) {
      c.labelNames[v] = n;
    }
    for (const auto& [v, n] : s.labels->names) {
      c.labelNames[v] = n;
    }
  }
  for (std::size_t i = 0; i < s.lesions.size(); ++i) {
    const LesionEntry& e = s.lesions[i];
    const std::string path = "lesions[" + std::to_string(i) + "]";
    LesionSpec spec;
    spec.centerMm = s.toWorld(e.centerMm);
    spec.radiiMm = {e.radiiMm[0], e.radiiMm[1], e.radiiMm[2]};
    spec.lobulation = e.lobulation;
    spec.seed = e.seed;
    spec.contrastHu = e.contrastHu;
    spec.edgeMm = e.edgeMm;
    spec.name = e.name;
    spec.label = e.label;
    if (spec.label == 0) {
      spec.label = labelValue(c.labelNames, e.name);
      for (int v = 1; spec.label == 0 && v < 256; ++v) {
        if (!c.labelNames.count(v)) {
          spec.label = v;
        }
      }
    }
    const std::size_t voxels = atField(s, path, [&] { return plantLesion(c.ct, c.labels, spec); });
    if (voxels == 0) {
      throw InputError(where(s, path + ".centerMm"), "the lesion lies outside the volume");
    }
    c.labelNames[spec.label] = e.name;
  }
  c.rules = buildTissueRules(s, c.labelNames);
  c.classes = classify(c.ct, &c.labels, c.rules);
  if (!s.score.tumour.empty()) {
    c.tumourLabel = labelValue(c.labelNames, s.score.tumour);
    if (c.tumourLabel == 0) {
      throw InputError(
          where(s, "score.tumour"),
          "no label named \"" + s.score.tumour + "\" (labels: " + labelList(c.labelNames) + ")");
    }
    if (auto it = c.rules.labelRules.find(c.tumourLabel); it != c.rules.labelRules.end()) {
      c.tumourClass = it->second;
    }
  }
  for (std::size_t i = 0; i < s.score.critical.size(); ++i) {
    const int v = labelValue(c.labelNames, s.score.critical[i]);
    if (v == 0) {
      throw InputError(where(s, "score.critical[" + std::to_string(i) + "]"),
                       "no label named \"" + s.score.critical[i] +
                           "\" (labels: " + labelList(c.labelNames) + ")");
    }
    c.criticalLabels[s.score.critical[i]] = v;
  }
  return c;
}

std::unique_ptr<devices::ToolDevice> makeDevice(const Scenario& s) {
  if (s.device.type == "scripted") {
    auto keys = atField(s, "device.keyframes", [&] {
      return devices::parseKeyframes(s.device.keyframes, "device.keyframes");
    });
    if (s.space == "RAS") {
      const glm::dquat flip(0.0, 0.0, 0.0, 1.0);  // half a turn about z: RAS <-> LPS
      for (auto& k : keys) {
        k.tipMm = {-k.tipMm.x, -k.tipMm.y, k.tipMm.z};
        k.orientation = flip * k.orientation;
      }
    }
    return std::make_unique<devices::ScriptedDevice>(std::move(keys));
  }
  if (s.device.type == "recording") {
    return std::make_unique<devices::ReplayDevice>(
        atField(s, "device.path", [&] { return devices::readRecording(s.device.path); }));
  }
  return makeHidDevice(s);
}

ZoneCounter::ZoneCounter(const AblationState& st, const LabelVolume& labels, int tumourLabel)
    : st_(st), labels_(labels), tumour_(tumourLabel), perBrick_(st.brickVersion().size(), {0, 0}) {}

void ZoneCounter::update() {
  const auto& ver = st_.brickVersion();
  const glm::ivec3 nb = st_.brickCounts();
  const glm::ivec3 n = st_.grid().size;
  const int b = 1 << AblationState::kBrickLog2;
  for (std::size_t i = 0; i < ver.size(); ++i) {
    if (ver[i] <= seen_) {
      continue;
    }
    const glm::ivec3 bi(int(i % std::size_t(nb.x)),
                        int((i / std::size_t(nb.x)) % std::size_t(nb.y)),
                        int(i / (std::size_t(nb.x) * std::size_t(nb.y))));
    std::array<std::size_t, 2> cnt{0, 0};
    for (int z = bi.z * b; z < std::min(n.z, (bi.z + 1) * b); ++z) {
      for (int y = bi.y * b; y < std::min(n.y, (bi.y + 1) * b); ++y) {
        for (int x = bi.x * b; x < std::min(n.x, (bi.x + 1) * b); ++x) {
          const std::size_t v = st_.grid().linear(x, y, z);
          if (st_.ablated(v)) {
            ++cnt[tumour_ > 0 && labels_[v] == tumour_ ? 0 : 1];
          }
        }
      }
    }
    total_[0] += cnt[0] - perBrick_[i][0];
    total_[1] += cnt[1] - perBrick_[i][1];
    perBrick_[i] = cnt;
  }
  seen_ = st_.version();
}

namespace {
devices::SafetyConfig safetyConfig(const Scenario& s) {
  devices::SafetyConfig cfg;
  cfg.staleAfterS = s.device.staleAfterS;
  return cfg;
}
}  // namespace

SessionStepper::SessionStepper(const Scenario& s, const Case& c,
                               std::unique_ptr<devices::ToolDevice> device, int threads,
                               std::function<void(const std::string&)> log)
    : s_(s),
      state_(c.classes, c.rules.table, s.precision),
      device_(std::move(device), safetyConfig(s),
              [log = std::move(log)](const devices::SafetyEvent& e) {
                if (!log) {
                  return;
                }
                char buf[32];
                std::snprintf(buf, sizeof buf, "t=%.3f s: ", e.timeS);
                log(buf + e.message);
              }),
      ds_(s.deposition),
      beam_(s.beam),
      dtS_(s.dtS),
      zone_(state_, c.labels, c.tumourLabel) {
  ds_.threads = threads;
  // raySpacingMm 0 (the default): half the smallest voxel spacing (docs/speed-vs-error.md).
  if (beam_.raySpacingMm == 0.0) {
    beam_.raySpacingMm = 0.5 * c.ct.grid().minSpacingMm();
  }
  if (c.tumourLabel > 0) {
    for (std::uint8_t l : c.labels.values()) {
      tumourVoxels_ += l == c.tumourLabel ? 1 : 0;
    }
  }
}

void SessionStepper::applyEdit(const devices::TissueEdit& e) {
  if (e.tissueClass < 0 || e.tissueClass > 255) {
    throw InputError("tissueClass", "no tissue class " + std::to_string(e.tissueClass));
  }
  state_.setTissueResponse(std::uint8_t(e.tissueClass), e.attenuationPerMm, e.thresholdJPerMl);
  zone_.update();  // a new threshold changes which voxels count as ablated
  if (editSink_) {
    editSink_(e);
  }
}

void SessionStepper::editTissue(int tissueClass, double attenuationPerMm, double thresholdJPerMl) {
  applyEdit({timeS(), tissueClass, attenuationPerMm, thresholdJPerMl});
}

void SessionStepper::scheduleTissueEdits(std::vector<devices::TissueEdit> edits) {
  scheduled_ = std::move(edits);
  nextScheduled_ = 0;
}

std::vector<devices::TissueEdit> recordedTissueEdits(const Scenario& s) {
  if (s.device.type != "recording") {
    return {};
  }
  return atField(s, "device.path", [&] { return devices::readRecording(s.device.path); })
      .tissueEdits;
}

SessionStepper::Step SessionStepper::step() {
  Step out;
  const double t = double(k_) * dtS_;
  while (nextScheduled_ < scheduled_.size() && scheduled_[nextScheduled_].timeS <= t) {
    applyEdit(scheduled_[nextScheduled_++]);
  }
  out.sample = device_.poll(t);
  out.energyOn = out.sample.state.energyOn && out.sample.state.powerW > 0.0;
  if (out.energyOn) {
    const auto d0 = std::chrono::steady_clock::now();
    const auto rays = atField(s_, "beam", [&] {
      return castRays(beam_, out.sample.state, out.sample.state.powerW * dtS_);
    });
    state_.deposit(rays, ds_);
    out.depositMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - d0).count();
  }
  zone_.update();
  ++k_;
  out.tEndS = double(k_) * dtS_;
  return out;
}

double SessionStepper::coverage() const {
  return tumourVoxels_ > 0 ? double(zone_.tumour()) / double(tumourVoxels_) : 0.0;
}

namespace {

void writeTextAtomic(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError(path.string(), "cannot write the file");
    }
    out << text;
    out.flush();
    if (!out) {
      throw InputError(path.string(), "write failed");
    }
  }
  fs::rename(tmp, path);
}

std::string frameName(double tS) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "frame_%07.1fs.png", tS);
  return buf;
}

json optionalNumber(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}

}  // namespace

render::Camera scenarioCamera(const Scenario& s, const Grid& g) {
  const CameraSpec& c = s.render.camera;
  if (c.framing) {
    return render::Camera::framing(g, s.toWorld(c.viewDir), s.toWorld(c.up), c.fovDeg);
  }
  if (c.projection == "orthographic") {
    return render::Camera::orthographic(s.toWorld(c.eyeMm), s.toWorld(c.targetMm), s.toWorld(c.up),
                                        c.heightMm);
  }
  return render::Camera::lookAt(s.toWorld(c.eyeMm), s.toWorld(c.targetMm), s.toWorld(c.up),
                                c.fovDeg);
}

Score scoreState(const Scenario& s, const Case& c, const AblationState& state) {
  const Grid& g = c.ct.grid();
  const Mask ablated = ablatedMask(state);
  const Mask tumour = c.tumourLabel > 0 ? labelMask(c.labels, std::uint8_t(c.tumourLabel))
                                        : Mask(g, std::uint8_t{0});
  std::map<std::string, Mask> critical;
  for (const auto& [name, v] : c.criticalLabels) {
    critical.emplace(name, labelMask(c.labels, std::uint8_t(v)));
  }
  ScoreOptions so;
  so.marginMm = s.score.marginMm;
  return atField(s, "score", [&] { return scoreAblation(tumour, ablated, critical, so); });
}

json scoreJson(const Scenario& s, const Score& score) {
  json structures = json::object();
  for (const auto& [name, st] : score.structures) {
    structures[name] = {{"ablatedMl", st.ablatedMl},
                        {"minDistanceMm", optionalNumber(st.minDistanceMm)}};
  }
  const std::string m = std::to_string(int(std::lround(s.score.marginMm)));
  return {{"tumour", s.score.tumour},
          {"tumourMl", score.tumourMl},
          {"tumourAblatedMl", score.tumourAblatedMl},
          {"coverage", score.coverage},
          {"residualTumourMl", score.residualTumourMl},
          {"minMarginMm", optionalNumber(score.minMarginMm)},
          {"marginMm", s.score.marginMm},
          {"marginHistogram",
           {{"below0", score.marginHistogram.belowZero},
            {"0to" + m, score.marginHistogram.belowMargin},
            {"atLeast" + m, score.marginHistogram.atLeastMargin}}},
          {"healthyAblatedMl", score.healthyAblatedMl},
          {"structures", structures}};
}

RunResult runScenario(const Scenario& s, RunOptions opt) {
  const auto t0 = std::chrono::steady_clock::now();
  Case c = loadCase(s);
  const Grid& g = c.ct.grid();
  const double voxelMl = g.voxelVolumeMl();
  std::vector<std::string> events;
  auto log = [&](const std::string& m) {
    events.push_back(m);
    if (opt.log) {
      opt.log(m);
    }
  };
  if (opt.writeOutputs) {
    fs::create_directories(opt.outDir);
  }
  std::vector<devices::TissueEdit> edits;
  if (!opt.device) {
    edits = recordedTissueEdits(s);
  }
  std::unique_ptr<devices::ToolDevice> dev = opt.device ? std::move(opt.device) : makeDevice(s);
  if (opt.recordTo && opt.recordTo->has_parent_path()) {
    fs::create_directories(opt.recordTo->parent_path());
  }
  devices::RecordingDevice* recorder = nullptr;
  if (opt.recordTo) {
    auto rec = std::make_unique<devices::RecordingDevice>(std::move(dev), *opt.recordTo);
    recorder = rec.get();
    dev = std::move(rec);
  }
  SessionStepper stepper(s, c, std::move(dev), opt.threads, log);
  stepper.scheduleTissueEdits(std::move(edits));
  if (recorder != nullptr) {
    stepper.setTissueEditSink([recorder](const devices::TissueEdit& e) { recorder->record(e); });
  }
  const AblationState& state = stepper.state();

  const double durationS = opt.durationS.value_or(s.durationS);
  const auto steps = std::int64_t(std::llround(durationS / s.dtS));
  if (steps < 1) {
    throw InputError(where(s, "simulation.durationS"), "shorter than one time step dtS");
  }

  RenderSpec rs = s.render;
  if (opt.renderSizePx) {
    rs.widthPx = rs.heightPx = *opt.renderSizePx;
  }
  render::RenderSettings rset;
  rset.widthPx = rs.widthPx;
  rset.heightPx = rs.heightPx;
  rset.threads = opt.threads;
  rset.gradientMix = rs.gradientMix;
  rset.charring = rs.charring;
  const render::Camera camera = scenarioCamera(s, g);
  render::VolumeRenderer renderer(c.ct, state,
                                  rs.transfer == "opaque"
                                      ? render::TransferFunction::opaqueSurface()
                                      : render::TransferFunction::semiTransparent());
  render::Overlays overlays;
  overlays.tumourClass = c.tumourClass;
  overlays.ablationOutline = true;

  // Frames at the requested times within the run, and always at its end.
  const double endS = double(steps) * s.dtS;
  std::vector<double> frameTimes;
  for (double t : rs.framesAtS) {
    if (t < endS - 0.5 * s.dtS) {
      frameTimes.push_back(t);
    }
  }
  frameTimes.push_back(endS);
  std::size_t nextFrame = 0;
  std::vector<std::string> written;
  double depositMs = 0.0, renderMs = 0.0;
  int frames = 0;

  const std::size_t tumourVoxels = stepper.tumourVoxels();
  const ZoneCounter& zone = stepper.zone();

  std::ostringstream csv;
  csv << "timeS,energyOn,powerW,deliveredJ,absorbedJ,escapedJ,cutoffJ,ablatedMl,tumourAblatedMl,"
         "coverage,healthyAblatedMl\n";
  std::vector<PlotPoint> coverageCurve, healthyCurve;
  ToolState lastPose;
  const bool tty = opt.progress && isatty(STDERR_FILENO) == 1;

  auto writeFrame = [&](double tS, const ToolState* pose) {
    if (!opt.writeOutputs) {
      return;
    }
    overlays.tool = pose != nullptr ? std::optional<ToolState>(*pose) : std::nullopt;
    const auto r0 = std::chrono::steady_clock::now();
    const render::Image& img = renderer.renderIncremental(camera, rset, overlays);
    renderMs += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - r0).count();
    ++frames;
    const std::string name = frameName(tS);
    images::writePng(opt.outDir / name, img);
    if (std::find(written.begin(), written.end(), name) == written.end()) {
      written.push_back(name);
    }
  };
  // Frames asked for at the start show the untouched case (the tool is not known yet).
  while (nextFrame < frameTimes.size() && frameTimes[nextFrame] < 0.5 * s.dtS) {
    writeFrame(0.0, nullptr);
    ++nextFrame;
  }
  for (std::int64_t k = 0; k < steps; ++k) {
    const SessionStepper::Step st = stepper.step();
    const devices::DeviceSample& sample = st.sample;
    lastPose = sample.state;
    const bool on = st.energyOn;
    depositMs += st.depositMs;
    const double tEnd = double(k + 1) * s.dtS;
    const Ledger& l = state.total();
    const double tumourMl = double(zone.tumour()) * voxelMl;
    const double healthyMl = double(zone.healthy()) * voxelMl;
    const double coverage = tumourVoxels > 0 ? double(zone.tumour()) / double(tumourVoxels) : 0.0;
    char row[512];
    std::snprintf(row, sizeof row, "%.6g,%d,%.6g,%.17g,%.17g,%.17g,%.17g,%.9g,%.9g,%.9g,%.9g\n",
                  tEnd, on ? 1 : 0, on ? sample.state.powerW : 0.0, l.emittedJ, l.absorbedJ,
                  l.escapedJ, l.cutoffJ, tumourMl + healthyMl, tumourMl, coverage, healthyMl);
    csv << row;
    coverageCurve.push_back({tEnd, coverage * 100.0});
    healthyCurve.push_back({tEnd, healthyMl});

    while (nextFrame < frameTimes.size() && frameTimes[nextFrame] <= tEnd + 0.5 * s.dtS) {
      writeFrame(tEnd, &sample.state);
      ++nextFrame;
    }
    if (tty) {
      const int w = 30;
      const int done = int(double(w) * double(k + 1) / double(steps));
      std::fprintf(stderr, "\r[%s%s] %3d%%  t = %.1f / %.1f s  coverage %5.1f%%",
                   std::string(std::size_t(done), '#').c_str(),
                   std::string(std::size_t(w - done), ' ').c_str(), int(100 * (k + 1) / steps),
                   tEnd, double(steps) * s.dtS, coverage * 100.0);
      std::fflush(stderr);
    }
  }
  if (tty) {
    std::fprintf(stderr, "\n");
  }

  // Score on the final state.
  const Score score = scoreState(s, c, state);
  const Mask ablated = ablatedMask(state);
  const Mask tumour = c.tumourLabel > 0 ? labelMask(c.labels, std::uint8_t(c.tumourLabel))
                                        : Mask(g, std::uint8_t{0});

  const Ledger& l = state.total();
  json report;
  report["scenario"] = {{"name", s.name}, {"file", s.file.filename().string()}};
  report["volume"] = {{"size", {g.size.x, g.size.y, g.size.z}},
                      {"spacingMm", {g.spacingMm.x, g.spacingMm.y, g.spacingMm.z}},
                      {"voxelMl", voxelMl}};
  report["energy"] = {{"emittedJ", l.emittedJ},
                      {"absorbedJ", l.absorbedJ},
                      {"escapedJ", l.escapedJ},
                      {"cutoffJ", l.cutoffJ},
                      {"imbalanceJ", l.imbalanceJ()}};
  report["ablatedMl"] = score.ablatedMl;
  report["score"] = scoreJson(s, score);
  report["timing"] = {
      {"depositMsPerStep", depositMs / double(steps)},
      {"renderMsPerFrame", frames > 0 ? renderMs / frames : 0.0},
      {"steps", steps},
      {"threads", opt.threads},
      {"wallS", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  report["stateHash"] = hexHash(state.stateHash());
  report["device"] = {{"name", stepper.deviceName()}, {"events", events}};
  report["simulation"] = {
      {"dtS", s.dtS}, {"durationS", double(steps) * s.dtS}, {"raySteps", l.raySteps}};

  if (opt.writeOutputs) {
    io::writeVolume(opt.outDir / "ablation.nrrd", ablated);
    io::writeVolume(opt.outDir / "energy.nrrd", state.energyVolume());
    writeTextAtomic(opt.outDir / "timeline.csv", csv.str());
    writePlot(opt.outDir / "timeline.png",
              "coverage (%) and healthy tissue ablated (mL) over time (s)",
              {{"coverage %", {0.1F, 0.8F, 0.2F}, coverageCurve},
               {"healthy mL", {0.9F, 0.3F, 0.2F}, healthyCurve}});
    written.insert(written.end(), {"ablation.nrrd", "energy.nrrd", "timeline.csv", "timeline.png"});
    if (rs.slices) {
      Mask shell =
          c.tumourLabel > 0 ? marginShell(tumour, s.score.marginMm) : Mask(g, std::uint8_t{0});
      std::vector<std::uint8_t> margin(shell.size());
      for (std::size_t i = 0; i < margin.size(); ++i) {
        margin[i] = (shell[i] != 0 || tumour[i] != 0) ? 1 : 0;
      }
      for (const auto& [axis, name] : {std::pair{render::SliceAxis::Axial, "axial"},
                                       std::pair{render::SliceAxis::Coronal, "coronal"},
                                       std::pair{render::SliceAxis::Sagittal, "sagittal"}}) {
        render::SliceSettings ss;
        ss.axis = axis;
        ss.throughMm = lastPose.tipMm;
        ss.windowHu = rs.windowHu;
        ss.levelHu = rs.levelHu;
        ss.tumourClass = c.tumourClass;
        const std::string file = std::string("slice_") + name + ".png";
        images::writePng(
            opt.outDir / file,
            render::renderSlice(c.ct, state, ss, c.tumourLabel > 0 ? &margin : nullptr));
        written.push_back(file);
      }
    }
    report["outputs"] = written;
    writeTextAtomic(opt.outDir / "report.json", report.dump(2) + "\n");
  }

  std::ostringstream sum;
  char line[256];
  sum << "Ablate run: " << s.name << "\n";
  std::snprintf(line, sizeof line, "  volume     %d x %d x %d voxels, %.3g x %.3g x %.3g mm\n",
                g.size.x, g.size.y, g.size.z, g.spacingMm.x, g.spacingMm.y, g.spacingMm.z);
  sum << line;
  std::snprintf(line, sizeof line,
                "  simulated  %.1f s in %lld steps of %.3g s (%s beam, %d thread%s)\n",
                double(steps) * s.dtS, static_cast<long long>(steps), s.dtS,
                beamTypeName(s.beam.shape), opt.threads, opt.threads == 1 ? "" : "s");
  sum << line;
  std::snprintf(line, sizeof line,
                "  energy     %.1f J emitted = %.1f absorbed + %.1f escaped + %.3g cut off\n",
                l.emittedJ, l.absorbedJ, l.escapedJ, l.cutoffJ);
  sum << line;
  std::snprintf(line, sizeof line, "  ablated    %.2f mL (tumour %.2f mL, healthy %.2f mL)\n",
                score.ablatedMl, score.tumourAblatedMl, score.healthyAblatedMl);
  sum << line;
  if (c.tumourLabel > 0) {
    std::snprintf(line, sizeof line, "  tumour     %.2f mL, coverage %.1f%%, residual %.2f mL\n",
                  score.tumourMl, score.coverage * 100.0, score.residualTumourMl);
    sum << line;
    if (score.minMarginMm) {
      std::snprintf(line, sizeof line,
                    "  margin     minimum %+.1f mm (target %.0f mm): %.0f%% < 0, %.0f%% < %.0f, "
                    "%.0f%% complete\n",
                    *score.minMarginMm, s.score.marginMm, 100 * score.marginHistogram.belowZero,
                    100 * score.marginHistogram.belowMargin, s.score.marginMm,
                    100 * score.marginHistogram.atLeastMargin);
      sum << line;
    }
  }
  for (const auto& [name, st] : score.structures) {
    std::snprintf(line, sizeof line, "  %-10s %.2f mL ablated, distance to zone %s\n", name.c_str(),
                  st.ablatedMl,
                  st.minDistanceMm
                      ? (std::to_string(*st.minDistanceMm).substr(0, 5) + " mm").c_str()
                      : "n/a");
    sum << line;
  }
  sum << "  state hash " << hexHash(state.stateHash()) << "\n";
  if (opt.writeOutputs) {
    sum << "  wrote      " << (opt.outDir / "report.json").string() << " and " << written.size() - 1
        << " more files\n";
  }
  return {report, sum.str()};
}

}  // namespace ablate::app
