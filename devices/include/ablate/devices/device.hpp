#pragma once
// The device interface: anything that moves the tool (HID pen, 6-DOF controller, foot pedal,
// scripted keyframes, a recording) is polled by the simulation at its fixed time step and
// answers a plain ToolState plus a status. Devices never see engine objects.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ablate/tool_state.hpp"

namespace ablate::devices {

enum class DeviceStatus : std::uint8_t {
  Ok,            // fresh input; the state is current
  Timeout,       // alive but no input for longer than the staleness limit (set by SafetyInterlock)
  Disconnected,  // unplugged, read error, or never opened
  Ended,         // a script or recording has no more samples
};
[[nodiscard]] std::string_view toString(DeviceStatus s);
// Inverse of toString; throws InputError(where, ...) for an unknown name.
[[nodiscard]] DeviceStatus deviceStatusFromString(std::string_view name, const std::string& where);

// One raw input report as read from the device (first byte = report ID when the descriptor
// uses report IDs), stamped in the device's time base (s).
struct RawReport {
  double timeS = 0.0;
  std::vector<std::uint8_t> bytes;
  friend bool operator==(const RawReport&, const RawReport&) = default;
};

struct DeviceSample {
  ToolState state;                       // state.energyOn = the switch as the device sees it
  DeviceStatus status = DeviceStatus::Ok;
  double lastInputS = 0.0;               // device time of the newest input behind `state`
  std::vector<RawReport> reports;        // raw HID reports consumed since the previous poll
  friend bool operator==(const DeviceSample&, const DeviceSample&) = default;
};

// Polled by one thread at increasing times. Implementations own whatever they read from.
class ToolDevice {
 public:
  virtual ~ToolDevice() = default;
  // The device's state at simulation time `timeS` (non-decreasing between calls).
  virtual DeviceSample poll(double timeS) = 0;
  // A short human-readable name for logs ("hid 056a:0081 WACOM Pen Tablet", "script").
  [[nodiscard]] virtual std::string name() const = 0;
  // True when input arrives on the wall clock (a plugged-in device), false for scripts and
  // recordings, which answer any simulation time at once. A live session paces its steps to
  // the wall clock so that the device's time stamps and the simulation's time agree.
  [[nodiscard]] virtual bool live() const { return false; }
};

}  // namespace ablate::devices
