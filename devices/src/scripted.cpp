#include "ablate/devices/scripted.hpp"

#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ablate/error.hpp"

namespace ablate::devices {
namespace {

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

double finiteNumber(const nlohmann::json& j, const std::string& path) {
  if (!j.is_number()) {
    throw InputError(path, "expected a number, got " + std::string(j.type_name()));
  }
  const double v = j.get<double>();
  if (!std::isfinite(v)) {
    throw InputError(path, "expected a finite number");
  }
  return v;
}

std::vector<double> numberArray(const nlohmann::json& j, std::size_t n, const std::string& path) {
  if (!j.is_array() || j.size() != n) {
    throw InputError(path, "expected an array of " + std::to_string(n) + " numbers");
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i) {
    std::string at = path;
    at += "[" + std::to_string(i) + "]";
    out.push_back(finiteNumber(j[i], at));
  }
  return out;
}

}  // namespace

std::vector<Keyframe> parseKeyframes(const nlohmann::json& keyframes, const std::string& jsonPath) {
  if (!keyframes.is_array()) {
    throw InputError(jsonPath, "expected an array of keyframes");
  }
  if (keyframes.empty()) {
    throw InputError(jsonPath, "needs at least one keyframe");
  }
  std::vector<Keyframe> out;
  for (std::size_t i = 0; i < keyframes.size(); ++i) {
    const std::string at = jsonPath + "[" + std::to_string(i) + "]";
    const auto& k = keyframes[i];
    if (!k.is_object()) {
      throw InputError(at, "expected an object");
    }
    for (const auto& [key, value] : k.items()) {
      if (key != "timeS" && key != "tipMm" && key != "direction" && key != "orientation" &&
          key != "energyOn" && key != "powerW") {
        throw InputError(
            at + "." + key,
            "unknown key (expected timeS, tipMm, direction or orientation, energyOn, powerW)");
      }
    }
    Keyframe f;
    if (!k.contains("timeS")) {
      throw InputError(at + ".timeS", "missing");
    }
    f.timeS = finiteNumber(k["timeS"], at + ".timeS");
    if (!out.empty() && !(f.timeS > out.back().timeS)) {
      throw InputError(at + ".timeS", f.timeS < out.back().timeS
                                          ? "time goes backwards (" + num(f.timeS) + " after " +
                                                num(out.back().timeS) + ")"
                                          : "time does not advance (" + num(f.timeS) + " twice)");
    }
    if (!k.contains("tipMm")) {
      throw InputError(at + ".tipMm", "missing");
    }
    const auto tip = numberArray(k["tipMm"], 3, at + ".tipMm");
    f.tipMm = {tip[0], tip[1], tip[2]};
    const bool hasDir = k.contains("direction"), hasQuat = k.contains("orientation");
    if (hasDir == hasQuat) {
      throw InputError(at, "needs exactly one of direction or orientation");
    }
    if (hasDir) {
      const auto d = numberArray(k["direction"], 3, at + ".direction");
      if (d[0] == 0.0 && d[1] == 0.0 && d[2] == 0.0) {
        throw InputError(at + ".direction", "must not be zero");
      }
      if (!std::isfinite(glm::length(glm::dvec3(d[0], d[1], d[2])))) {
        throw InputError(at + ".direction", "its length overflows a double: scale it down");
      }
      f.orientation = orientationFromDirection({d[0], d[1], d[2]});
    } else {
      const auto q = numberArray(k["orientation"], 4, at + ".orientation");
      const glm::dquat quat(q[0], q[1], q[2], q[3]);
      const double len = glm::length(quat);
      if (!std::isfinite(len)) {
        throw InputError(at + ".orientation", "its length overflows a double: scale it down");
      }
      if (!(len > 0.0)) {
        throw InputError(at + ".orientation", "quaternion [w,x,y,z] must not be zero");
      }
      f.orientation = quat / len;
    }
    if (k.contains("energyOn")) {
      if (!k["energyOn"].is_boolean()) {
        throw InputError(at + ".energyOn", "expected true or false");
      }
      f.energyOn = k["energyOn"].get<bool>();
    }
    if (k.contains("powerW")) {
      f.powerW = finiteNumber(k["powerW"], at + ".powerW");
      if (f.powerW < 0.0) {
        throw InputError(at + ".powerW", "must be >= 0 W, got " + num(f.powerW));
      }
    }
    out.push_back(f);
  }
  return out;
}

ScriptedDevice::ScriptedDevice(std::vector<Keyframe> keyframes, std::string name)
    : keys_(std::move(keyframes)), name_(std::move(name)) {
  if (keys_.empty()) {
    throw InputError(name_, "a script needs at least one keyframe");
  }
  for (std::size_t i = 1; i < keys_.size(); ++i) {
    ABLATE_CHECK_LT(keys_[i - 1].timeS, keys_[i].timeS);
  }
}

DeviceSample ScriptedDevice::poll(double timeS) {
  // Polls come at non-decreasing times; restart the search if a caller goes back.
  if (segment_ > 0 && timeS < keys_[segment_].timeS) {
    segment_ = 0;
  }
  while (segment_ + 1 < keys_.size() && keys_[segment_ + 1].timeS <= timeS) {
    ++segment_;
  }
  const Keyframe& a = keys_[segment_];
  DeviceSample s;
  s.state.energyOn = a.energyOn;
  s.state.powerW = a.powerW;
  s.state.timeS = timeS;
  s.lastInputS = timeS;
  if (segment_ + 1 < keys_.size() && timeS > a.timeS) {
    const Keyframe& b = keys_[segment_ + 1];
    const double u = (timeS - a.timeS) / (b.timeS - a.timeS);
    s.state.tipMm = a.tipMm + (b.tipMm - a.tipMm) * u;
    s.state.orientation = glm::normalize(glm::slerp(a.orientation, b.orientation, u));
  } else {
    s.state.tipMm = a.tipMm;
    s.state.orientation = a.orientation;
  }
  return s;
}

}  // namespace ablate::devices
