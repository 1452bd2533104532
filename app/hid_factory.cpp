// device.type "hid": a live device through the devices layer's opener (hidapi when built).
#include "ablate/devices/open.hpp"
#include "session.hpp"

namespace ablate::app {

std::unique_ptr<devices::ToolDevice> makeHidDevice(const Scenario& s) {
  const std::string spec = s.device.path.empty() ? "hid" : "hid:" + s.device.path.string();
  try {
    devices::HidOpenOptions options;
    options.readTimeoutMs = s.device.readTimeoutMs;
    options.mapping.pen.energy = s.device.penEnergy;
    return devices::openDevice(spec, options);
  } catch (const InputError& e) {
    throw InputError(s.file.string() + ": device", e.what());
  }
}

}  // namespace ablate::app
