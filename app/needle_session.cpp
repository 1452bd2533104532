#include "needle_session.hpp"

namespace ablate::app {

namespace {
// Due when the poll's time reaches the requested time (poll times are k·dtS, which may fall a
// rounding error short of a time written in the file).
constexpr double kDueToleranceS = 1e-9;

nlohmann::json vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }
}  // namespace

std::optional<NeedleTrack> makeNeedleTrack(const Scenario& s, const Case& c) {
  if (!s.needle) {
    return std::nullopt;
  }
  std::map<std::string, int> values;
  for (const auto& [value, name] : c.labelNames) {
    values.emplace(name, value);
  }
  return std::optional<NeedleTrack>(std::in_place, c.ct, &c.labels, values, s.score.critical,
                                    s.needle->settings, s.file.string());
}

ScanRequestDevice::ScanRequestDevice(std::unique_ptr<devices::ToolDevice> inner,
                                     std::vector<double> scansAtS)
    : inner_(std::move(inner)), scansAtS_(std::move(scansAtS)) {}

devices::DeviceSample ScanRequestDevice::poll(double timeS) {
  devices::DeviceSample s = inner_->poll(timeS);
  while (nextScript_ < scansAtS_.size() && scansAtS_[nextScript_] <= timeS + kDueToleranceS) {
    ++pending_;
    ++nextScript_;
  }
  pending_ += live_.exchange(0);
  const bool down = pending_ > 0 && !lastDown_;
  if (down) {
    --pending_;
    s.state.buttons |= kScanRequestBit;
  }
  lastDown_ = down;
  return s;
}

nlohmann::json needleJson(const NeedleReport& r) {
  nlohmann::json j;
  j["entryMm"] = r.entryMm ? vec(*r.entryMm) : nlohmann::json(nullptr);
  j["insertions"] = r.insertions;
  j["repositionings"] = r.repositionings;
  j["trackLengthMm"] = r.trackLengthMm;
  j["structuresCrossed"] = nlohmann::json::object();
  for (const auto& [name, lengthMm] : r.structuresCrossed) {
    j["structuresCrossed"][name] = lengthMm;
  }
  j["criticalPunctures"] = r.criticalPunctures;
  j["punctures"] = nlohmann::json::array();
  for (const NeedlePuncture& p : r.punctures) {
    j["punctures"].push_back(
        {{"timeS", p.timeS}, {"structure", p.structure}, {"pointMm", vec(p.pointMm)}});
  }
  j["controlScans"] = r.controlScans;
  j["scans"] = nlohmann::json::array();
  for (const ControlScan& c : r.scans) {
    j["scans"].push_back({{"timeS", c.timeS},
                          {"centreMm", vec(c.centreMm)},
                          {"axis", vec(c.axis)},
                          {"fromMm", c.fromMm},
                          {"toMm", c.toMm},
                          {"firstSlice", c.firstSlice},
                          {"lastSlice", c.lastSlice},
                          {"dlpMGyCm", c.dlpMGyCm}});
  }
  j["doseLengthProductMGyCm"] = r.doseLengthProductMGyCm;
  j["timeToFirstEnergyS"] =
      r.timeToFirstEnergyS ? nlohmann::json(*r.timeToFirstEnergyS) : nlohmann::json(nullptr);
  return j;
}

}  // namespace ablate::app
