#pragma once
// Opening a device from a command-line spec, for `ablate record` and the viewer:
//   hid            the first HID interface whose role is pen, 6-DOF or pedal
//   hid:PATH       that hidapi path (e.g. hid:/dev/hidraw3)
//   replay:FILE    a recording made by Recorder (JSON Lines)
//   hidrec:FILE    a hid-recorder capture (R:/I:/E: lines) played at its time stamps
// The result is bare: wrap it in SafetyInterlock (and RecordingDevice to record).
#include <memory>
#include <string>

#include "ablate/devices/device.hpp"
#include "ablate/devices/hid_live.hpp"
#include "ablate/devices/hid_tool.hpp"

namespace ablate::devices {

// Throws InputError naming the spec for an unknown kind or a device that cannot be opened.
[[nodiscard]] std::unique_ptr<ToolDevice> openDevice(const std::string& spec, const ToolMapping& mapping = {});
// The same, with the live reader's options as well (the mapping is `options.mapping`).
[[nodiscard]] std::unique_ptr<ToolDevice> openDevice(const std::string& spec, const HidOpenOptions& options);

}  // namespace ablate::devices
