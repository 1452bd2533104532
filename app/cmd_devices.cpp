// `ablate devices`: list HID devices with their inferred role, or explain a report descriptor
// and decode hid-recorder reports into JSON Lines of usage values and tool states (bring-up).
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "commands.hpp"

#include "ablate/devices/hid_descriptor.hpp"
#include "ablate/devices/hid_files.hpp"
#include "ablate/devices/hid_live.hpp"
#include "ablate/devices/hid_tool.hpp"
#include "ablate/error.hpp"

namespace ablate::app {
namespace {

using namespace ablate::devices;

struct DevicesOptions {
  std::string descriptor;
  std::string reports;
  std::string id;  // VID:PID
  bool explain = false;
};

std::string hex4(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "%04x", v);
  return b;
}

std::optional<DeviceIdentity> parseId(const std::string& text) {
  if (text.empty()) {
    return std::nullopt;
  }
  const auto colon = text.find(':');
  try {
    if (colon == std::string::npos) {
      throw std::invalid_argument(text);
    }
    std::size_t a = 0, b = 0;
    const auto vid = std::stoul(text.substr(0, colon), &a, 16);
    const auto pid = std::stoul(text.substr(colon + 1), &b, 16);
    if (a != colon || b != text.size() - colon - 1 || vid > 0xFFFF || pid > 0xFFFF) {
      throw std::invalid_argument(text);
    }
    return DeviceIdentity{static_cast<std::uint16_t>(vid), static_cast<std::uint16_t>(pid), ""};
  } catch (const std::exception&) {
    throw InputError("--id", "expected VID:PID in hex (e.g. 056a:0081), got \"" + text + "\"");
  }
}

int listDevices() {
  if (!hidBackendAvailable()) {
    std::cout << "this build has no hidapi backend; only scripts and recordings are available\n";
    return 0;
  }
  const auto all = enumerateHid();
  if (all.empty()) {
    std::cout << "no HID devices found\n";
  }
  for (const auto& d : all) {
    std::string role;
    try {
      role = std::string(toString(
          HidDecoder(parseReportDescriptor(readHidDescriptor(d.path), d.path), d.identity).role()));
    } catch (const InputError& e) {
      role = "unknown (" + e.problem() + ")";
    }
    std::cout << hex4(d.identity.vendorId) << ":" << hex4(d.identity.productId) << "  " << role
              << "  \"" << d.identity.product << "\"  " << d.path << "  interface "
              << d.interfaceNumber << "\n";
  }
  return 0;
}

void explain(const HidDecoder& dec, std::ostream& os) {
  const auto& d = dec.descriptor();
  os << "role: " << toString(dec.role())
     << (d.usesReportIds ? "; reports carry an ID byte\n" : "; no report IDs\n");
  for (std::size_t i = 0; i < d.collections.size(); ++i) {
    int depth = 0;
    for (int p = d.collections[i].parent; p >= 0;
         p = d.collections[static_cast<std::size_t>(p)].parent) {
      ++depth;
    }
    static const char* types[] = {"physical",    "application",  "logical",       "report",
                                  "named array", "usage switch", "usage modifier"};
    const auto t = d.collections[i].type;
    os << std::string(2 * static_cast<std::size_t>(depth), ' ') << "collection " << i << " ("
       << (t < 7 ? types[t] : "vendor") << "): " << usageName(d.collections[i].usage) << "\n";
  }
  for (const auto& f : d.fields) {
    static const char* kinds[] = {"input", "output", "feature"};
    os << "  " << kinds[static_cast<int>(f.kind)] << " report " << int(f.reportId) << " bits "
       << f.bitOffset << "+" << f.count << "x" << f.bitSize << ": ";
    if (f.isConstant()) {
      os << "padding\n";
      continue;
    }
    os << (f.isVariable() ? "variable" : "array") << (f.isRelative() ? " relative" : "")
       << " logical " << f.logicalMin << ".." << f.logicalMax;
    if (f.physicalMin != f.logicalMin || f.physicalMax != f.logicalMax) {
      os << " physical " << f.physicalMin << ".." << f.physicalMax;
    }
    if (f.unit != 0) {
      os << " unit 0x" << hex4(f.unit) << " exp " << f.unitExponent;
    }
    os << " usages ";
    if (f.usages.size() > 4 && !f.isVariable()) {
      os << usageName(f.usages.front()) << " .. " << usageName(f.usages.back()) << " ("
         << f.usages.size() << ")";
    } else {
      for (std::size_t k = 0; k < f.usages.size(); ++k) {
        os << (k ? ", " : "") << usageName(f.usages[k]);
      }
    }
    os << "\n";
  }
  for (const auto& r : {ReportKind::Input}) {
    std::vector<int> seen;
    for (const auto& f : d.fields) {
      if (f.kind == r && std::find(seen.begin(), seen.end(), f.reportId) == seen.end()) {
        seen.push_back(f.reportId);
      }
    }
    for (const int id : seen) {
      os << "  input report " << id << ": " << d.reportBytes(r, static_cast<std::uint8_t>(id))
         << " payload bytes\n";
    }
  }
}

int runDevices(const DevicesOptions& o) {
  if (o.descriptor.empty() && o.reports.empty()) {
    return listDevices();
  }
  HidRecording rec;
  if (!o.reports.empty()) {
    rec = readHidRecorder(o.reports);
    if (rec.reports.empty()) {
      throw InputError(o.reports, "no \"E: <seconds> <length> <bytes...>\" report lines; "
                                  "expected hid-recorder output");
    }
  }
  std::vector<std::uint8_t> bytes =
      o.descriptor.empty() ? rec.descriptor : readDescriptorFile(o.descriptor);
  if (bytes.empty()) {
    throw InputError(o.reports, "no --descriptor given and no R: line in the reports file");
  }
  std::optional<DeviceIdentity> id = parseId(o.id);
  if (!id) {
    id = rec.identity;
  }
  const std::string where = o.descriptor.empty() ? o.reports + ": R:" : o.descriptor;
  const HidDecoder dec(parseReportDescriptor(bytes, where), id);
  if (o.reports.empty() || o.explain) {
    explain(dec, o.reports.empty() ? std::cout : std::cerr);
  }
  if (o.reports.empty()) {
    return 0;
  }
  HidToolMapper mapper(dec.role(), ToolMapping{});
  int lineNo = 0;
  for (const auto& r : rec.reports) {
    ++lineNo;
    nlohmann::json line = {{"t", r.timeS}};
    try {
      nlohmann::json usages = nlohmann::json::array();
      const auto values = dec.decode(r.bytes, o.reports + ": report " + std::to_string(lineNo));
      for (const auto& v : values) {
        usages.push_back({{"usage", usageName(v.usage)},
                          {"code", "0x" + hex4(v.usage >> 16) + hex4(v.usage & 0xFFFFU)},
                          {"value", v.value},
                          {"physical", v.physical}});
      }
      mapper.apply(values);
      const ToolState s = mapper.advance(r.timeS);
      line["reportId"] = values.empty() ? 0 : values.front().reportId;
      line["usages"] = usages;
      line["tool"] = {{"tipMm", {s.tipMm.x, s.tipMm.y, s.tipMm.z}},
                      {"direction", {s.direction().x, s.direction().y, s.direction().z}},
                      {"energyOn", s.energyOn},
                      {"powerW", s.powerW},
                      {"buttons", s.buttons}};
    } catch (const InputError& e) {
      line["error"] = e.what();  // a report the descriptor does not explain: shown, not fatal
    }
    std::cout << line.dump() << "\n";
  }
  return 0;
}

}  // namespace

CommandRunner registerDevices(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("devices", "list HID devices and their roles, or explain a descriptor");
  auto o = std::make_shared<DevicesOptions>();
  cmd->add_option("--descriptor", o->descriptor, "report descriptor file (raw bytes or hex text)");
  cmd->add_option("--reports", o->reports, "hid-recorder file (E: lines; R:/I: used when present)");
  cmd->add_option("--id", o->id, "VID:PID for device quirks and role (hex), e.g. 056a:0081");
  cmd->add_flag("--explain", o->explain, "with --reports: also explain the descriptor on stderr");
  return [cmd, o]() { return *cmd ? runDevices(*o) : -1; };
}

}  // namespace ablate::app
