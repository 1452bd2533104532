// Built when hidapi is not found: the live backend is absent, everything else works.
#include "ablate/devices/hid_live.hpp"
#include "ablate/error.hpp"

namespace ablate::devices {

bool hidBackendAvailable() { return false; }
std::vector<HidDeviceInfo> enumerateHid() { return {}; }
std::vector<std::uint8_t> readHidDescriptor(const std::string& path) {
  throw InputError(path, "this build has no hidapi backend (install libhidapi-dev and reconfigure)");
}
std::unique_ptr<HidToolDevice> openHidDevice(const std::string& path,
                                             const HidOpenOptions& /*options*/) {
  throw InputError(path, "this build has no hidapi backend (install libhidapi-dev and reconfigure)");
}

}  // namespace ablate::devices
