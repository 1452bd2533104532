#include "ablate/devices/open.hpp"

#include "ablate/devices/hid_files.hpp"
#include "ablate/devices/hid_live.hpp"
#include "ablate/devices/recording.hpp"
#include "ablate/error.hpp"

namespace ablate::devices {

std::unique_ptr<ToolDevice> openDevice(const std::string& spec, const ToolMapping& mapping) {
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
    return std::make_unique<HidToolDevice>(std::move(decoder), mapping,
                                           std::make_unique<RecordedReportSource>(std::move(rec.reports)),
                                           "hid-recorder " + arg);
  }
  if (kind == "hid") {
    HidOpenOptions options;
    options.mapping = mapping;
    if (!arg.empty()) {
      return openHidDevice(arg, options);
    }
    for (const auto& d : enumerateHid()) {
      try {
        const auto role = HidDecoder(parseReportDescriptor(readHidDescriptor(d.path), d.path), d.identity).role();
        if (role != DeviceRole::Unknown) {
          return openHidDevice(d.path, options);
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
