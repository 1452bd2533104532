#include "ablate/devices/open.hpp"
#include "ablate/devices/reconnect.hpp"

#include "ablate/devices/hid_files.hpp"
#include "ablate/devices/hid_live.hpp"
#include "ablate/devices/recording.hpp"
#include "ablate/error.hpp"

namespace ablate::devices {

namespace {
// A live interface that is reopened when it comes back after an unplug. Opening it now makes a
// device that is not there at all fail here, with the reason.
std::unique_ptr<ToolDevice> reconnecting(const std::string& path, const HidOpenOptions& options) {
  std::unique_ptr<ToolDevice> first = openHidDevice(path, options);
  const std::string name = first->name();
  return std::make_unique<ReconnectingDevice>(
      [path, options] { return std::unique_ptr<ToolDevice>(openHidDevice(path, options)); },
      std::move(first), name);
}
}  // namespace

std::unique_ptr<ToolDevice> openDevice(const std::string& spec, const ToolMapping& mapping) {
  HidOpenOptions options;
  options.mapping = mapping;
  return openDevice(spec, options);
}

std::unique_ptr<ToolDevice> openDevice(const std::string& spec, const HidOpenOptions& options) {
  const ToolMapping& mapping = options.mapping;
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "replay" && !arg.empty()) {
    return std::make_unique<ReplayDevice>(readRecording(arg));
  }
  if (kind == "hidrec" && !arg.empty()) {
    auto rec = readHidRecorder(arg);
    if (rec.descriptor.empty()) {
      throw InputError(arg, "hid-recorder file has no R: descriptor line");
    }
    HidDecoder decoder(parseReportDescriptor(rec.descriptor, arg + ": R:"), rec.identity);
    return std::make_unique<HidToolDevice>(
        std::move(decoder), mapping, std::make_unique<RecordedReportSource>(std::move(rec.reports)),
        "hid-recorder " + arg);
  }
  if (kind == "hid") {
    if (!arg.empty()) {
      return reconnecting(arg, options);
    }
    for (const auto& d : enumerateHid()) {
      try {
        const auto role =
            HidDecoder(parseReportDescriptor(readHidDescriptor(d.path), d.path), d.identity).role();
        if (role != DeviceRole::Unknown) {
          return reconnecting(d.path, options);
        }
      } catch (const InputError&) {
        // unreadable interfaces (permissions, vendor blobs) are skipped
      }
    }
    throw InputError(spec, hidBackendAvailable() ? "no pen, 6-DOF or pedal HID device found"
                                                 : "this build has no hidapi backend");
  }
  throw InputError(spec, "unknown device (expected hid, hid:PATH, replay:FILE or hidrec:FILE)");
}

}  // namespace ablate::devices
