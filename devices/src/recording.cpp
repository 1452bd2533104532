#include "ablate/devices/recording.hpp"

#include <cerrno>
#include <fstream>
#include <iostream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "ablate/devices/hid_files.hpp"
#include "ablate/error.hpp"
#include "ablate/regular_file.hpp"

namespace ablate::devices {
namespace {

// nlohmann's message without its "[json.exception.type_error.302] " tag: one line for users.
std::string jsonProblem(const nlohmann::json::exception& e) {
  const std::string m = e.what();
  const auto close = m.find("] ");
  return m.rfind("[json.exception.", 0) == 0 && close != std::string::npos ? m.substr(close + 2) : m;
}


constexpr const char* kFormat = "ablate-tool-recording";

std::string toHex(const std::vector<std::uint8_t>& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (const auto b : bytes) {
    out += digits[b >> 4];
    out += digits[b & 15];
  }
  return out;
}

std::vector<std::uint8_t> fromHex(const std::string& hex, const std::string& where) {
  if (hex.size() % 2 != 0) {
    throw InputError(where, "hex string of odd length");
  }
  std::string spaced;
  for (std::size_t i = 0; i < hex.size(); i += 2) {
    spaced += hex.substr(i, 2) + " ";
  }
  return parseHexBytes(spaced, where);
}

// nlohmann writes doubles in the shortest form that reads back to the same bits.
nlohmann::json toJson(const DeviceSample& s) {
  const ToolState& t = s.state;
  nlohmann::json reports = nlohmann::json::array();
  for (const auto& r : s.reports) {
    reports.push_back({{"t", r.timeS}, {"hex", toHex(r.bytes)}});
  }
  return {{"t", t.timeS},
          {"status", std::string(toString(s.status))},
          {"lastInputS", s.lastInputS},
          {"tipMm", {t.tipMm.x, t.tipMm.y, t.tipMm.z}},
          {"orientation", {t.orientation.w, t.orientation.x, t.orientation.y, t.orientation.z}},
          {"energyOn", t.energyOn},
          {"powerW", t.powerW},
          {"buttons", t.buttons},
          {"reports", reports}};
}

DeviceSample fromJson(const nlohmann::json& j, const std::string& where) {
  try {
    DeviceSample s;
    s.state.timeS = j.at("t").get<double>();
    s.status = deviceStatusFromString(j.at("status").get<std::string>(), where + ": status");
    s.lastInputS = j.at("lastInputS").get<double>();
    const auto& tip = j.at("tipMm");
    const auto& q = j.at("orientation");
    if (tip.size() != 3 || q.size() != 4) {
      throw InputError(where, "tipMm needs 3 numbers, orientation 4");
    }
    s.state.tipMm = {tip.at(0).get<double>(), tip.at(1).get<double>(), tip.at(2).get<double>()};
    s.state.orientation = glm::dquat(q.at(0).get<double>(), q.at(1).get<double>(), q.at(2).get<double>(),
                                     q.at(3).get<double>());
    s.state.energyOn = j.at("energyOn").get<bool>();
    s.state.powerW = j.at("powerW").get<double>();
    s.state.buttons = j.at("buttons").get<std::uint32_t>();
    for (const auto& r : j.at("reports")) {
      s.reports.push_back(
          {r.at("t").get<double>(), fromHex(r.at("hex").get<std::string>(), where)});
    }
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where, "bad sample: " + jsonProblem(e));
  }
}

TissueEdit tissueEditFromJson(const nlohmann::json& j, const std::string& where) {
  try {
    const auto& e = j.at("tissueEdit");
    TissueEdit out;
    out.timeS = j.at("t").get<double>();
    out.tissueClass = e.at("class").get<int>();
    out.attenuationPerMm = e.at("attenuationPerMm").get<double>();
    out.thresholdJPerMl = e.at("thresholdJPerMl").get<double>();
    return out;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where, "bad tissue edit: " + jsonProblem(e));
  }
}

// A value as JSON, cut to 40 characters for an error message.
std::string shown(const nlohmann::json& j) {
  const std::string text = j.dump();
  return text.size() > 40 ? text.substr(0, 37) + "..." : text;
}

// The first line: {"format": "ablate-tool-recording", "version": 1, "device": NAME}.
std::string checkHeader(const nlohmann::json& j, const std::string& where) {
  const std::string expected = std::string("; expected an ") + kFormat + " version 1 header";
  if (!j.is_object()) {
    throw InputError(where, std::string("the header is not an object") + expected);
  }
  const auto format = j.find("format");
  if (format == j.end() || !format->is_string() || *format != kFormat) {
    throw InputError(where, "format: " + (format == j.end() ? "missing" : shown(*format)) +
                                expected);
  }
  const auto version = j.find("version");
  if (version == j.end() || !version->is_number_integer() || *version != 1) {
    throw InputError(where, "version: " + (version == j.end() ? "missing" : shown(*version)) +
                                expected);
  }
  const auto device = j.find("device");
  if (device != j.end() && !device->is_string()) {
    throw InputError(where, "device: expected a string, got " + shown(*device));
  }
  return device == j.end() ? std::string() : device->get<std::string>();
}

}  // namespace

std::string_view toString(DeviceStatus s) {
  switch (s) {
    case DeviceStatus::Ok: return "ok";
    case DeviceStatus::Timeout: return "timeout";
    case DeviceStatus::Disconnected: return "disconnected";
    case DeviceStatus::Ended: return "ended";
  }
  return "?";
}

DeviceStatus deviceStatusFromString(std::string_view name, const std::string& where) {
  for (auto s :
       {DeviceStatus::Ok, DeviceStatus::Timeout, DeviceStatus::Disconnected, DeviceStatus::Ended}) {
    if (toString(s) == name) {
      return s;
    }
  }
  throw InputError(where, "unknown status \"" + std::string(name) + "\" (expected ok, timeout, disconnected, ended)");
}

Recorder::Recorder(const std::filesystem::path& file, const std::string& deviceName) : path_(file) {
  file_ = std::fopen(file.c_str(), "wb");
  if (file_ == nullptr) {
    throw InputError(file.string(), "cannot create: " + std::error_code(errno, std::generic_category()).message());
  }
  const std::string header =
      nlohmann::json{{"format", kFormat}, {"version", 1}, {"device", deviceName}}.dump() + "\n";
  if (std::fputs(header.c_str(), file_) < 0 || std::fflush(file_) != 0) {
    throw InputError(file.string(), "cannot write");
  }
}

Recorder::~Recorder() {
  if (file_ != nullptr) {
    std::fclose(file_);
  }
}

void Recorder::write(const DeviceSample& sample) {
  writeLine(toJson(sample).dump() + "\n");
}

void Recorder::write(const TissueEdit& edit) {
  const nlohmann::json j = {{"t", edit.timeS},
                            {"tissueEdit",
                             {{"class", edit.tissueClass},
                              {"attenuationPerMm", edit.attenuationPerMm},
                              {"thresholdJPerMl", edit.thresholdJPerMl}}}};
  writeLine(j.dump() + "\n");
}

void Recorder::writeLine(const std::string& line) {
  // One fwrite per line, then flush: a crash leaves whole lines plus at most one torn line.
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0) {
    throw InputError(path_.string(), "cannot write");
  }
}

RecordingDevice::RecordingDevice(std::unique_ptr<ToolDevice> inner, const std::filesystem::path& file)
    : inner_(std::move(inner)), recorder_(file, inner_ ? inner_->name() : std::string()) {
  ABLATE_CHECK(inner_ != nullptr);
}

DeviceSample RecordingDevice::poll(double timeS) {
  DeviceSample s = inner_->poll(timeS);
  recorder_.write(s);
  return s;
}

Recording readRecording(const std::filesystem::path& file) {
  requireRegularFile(file, "tool recording");
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(file.string(), "cannot open recording");
  }
  Recording rec;
  std::string line;
  int lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    const std::string where = file.string() + ":" + std::to_string(lineNo);
    if (in.eof()) {  // no newline after it: the writer died mid-line
      rec.truncated = true;
      if (lineNo > 1) {
        std::cerr << "warning: " << where << ": torn last line (the recorder stopped mid-line) "
                  << "dropped; replaying the " << rec.samples.size() << " complete sample(s)\n";
      }
      break;
    }
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::parse_error& e) {
      throw InputError(where, "not JSON: " + jsonProblem(e));
    }
    if (lineNo == 1) {
      rec.deviceName = checkHeader(j, where);
      continue;
    }
    if (j.is_object() && j.contains("tissueEdit")) {
      rec.tissueEdits.push_back(tissueEditFromJson(j, where));
      continue;
    }
    rec.samples.push_back(fromJson(j, where));
  }
  if (lineNo == 0 || (lineNo == 1 && rec.truncated)) {
    throw InputError(file.string(), "empty recording (no header)");
  }
  return rec;
}

ReplayDevice::ReplayDevice(Recording recording) : rec_(std::move(recording)) {
  if (rec_.samples.empty()) {
    throw InputError(rec_.deviceName, "recording holds no samples");
  }
}

DeviceSample ReplayDevice::poll(double timeS) {
  std::size_t n = next_;
  while (n < rec_.samples.size() && rec_.samples[n].state.timeS <= timeS) {
    ++n;
  }
  const bool fresh = n > next_;
  next_ = n;
  DeviceSample s = rec_.samples[next_ == 0 ? 0 : next_ - 1];
  if (!fresh) {
    s.reports.clear();
  }
  if (next_ == rec_.samples.size() && timeS > s.state.timeS) {
    s.status = DeviceStatus::Ended;
    s.state.energyOn = false;
  }
  return s;
}

}  // namespace ablate::devices
