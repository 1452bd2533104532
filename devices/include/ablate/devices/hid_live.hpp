#pragma once
// Live HID devices through hidapi (built when hidapi is found: ABLATE_HAVE_HIDAPI). Enumeration,
// the report descriptor (sysfs, else the HIDIOCGRDESC ioctl: hidapi 0.13 has no call for it),
// and a reader thread feeding HidToolDevice, so live input goes through the same decoder,
// mapper and safety interlock as recordings.
#include <memory>
#include <string>
#include <vector>

#include "ablate/devices/hid_tool.hpp"

namespace ablate::devices {

struct HidDeviceInfo {
  std::string path;  // hidapi path, e.g. /dev/hidraw3
  DeviceIdentity identity;
  std::string manufacturer;
  int interfaceNumber = -1;
  std::uint16_t usagePage = 0, usage = 0;  // of the first application collection, as hidapi reports it
};

// True when this build has the hidapi backend.
[[nodiscard]] bool hidBackendAvailable();
// All HID interfaces; empty without the backend. Throws InputError if hidapi cannot start.
[[nodiscard]] std::vector<HidDeviceInfo> enumerateHid();
// The report descriptor of an interface by its hidapi path; throws InputError naming the path.
[[nodiscard]] std::vector<std::uint8_t> readHidDescriptor(const std::string& path);

struct HidOpenOptions {
  // hid_read_timeout(ms) lets the reader stop promptly; blocking reads (-1) are what work under
  // umockdev's preload, which does not wrap poll().
  int readTimeoutMs = 50;
  ToolMapping mapping;
};

// Opens the interface at `path`: descriptor, role, reader thread. Throws InputError when it
// cannot be opened or its descriptor is malformed. Unplugging it makes poll() answer
// Disconnected on the next tick; the safety interlock then turns energy off.
[[nodiscard]] std::unique_ptr<HidToolDevice> openHidDevice(const std::string& path,
                                                           const HidOpenOptions& options = {});

}  // namespace ablate::devices
