#pragma once
// A device that comes back: wraps a live device and, once it reports Disconnected (unplugged,
// read error) or could not be opened, tries to open it again at most every `retryS` of poll
// time. Until it is back every poll answers Disconnected with the last known pose, so the
// SafetyInterlock outside keeps energy off, and after the return it demands a fresh press.
#include <functional>
#include <memory>
#include <string>

#include "ablate/devices/device.hpp"

namespace ablate::devices {

class ReconnectingDevice final : public ToolDevice {
 public:
  // `open` returns a freshly opened device or throws InputError when it is not there.
  using Opener = std::function<std::unique_ptr<ToolDevice>()>;
  // `first`: the device as already opened (may be null: opened on the first poll).
  ReconnectingDevice(Opener open, std::unique_ptr<ToolDevice> first, std::string name,
                     double retryS = 0.5, std::function<void(const std::string&)> log = {});
  DeviceSample poll(double timeS) override;
  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] bool live() const override { return true; }  // a plugged-in device, present or not
  [[nodiscard]] int reconnects() const { return reconnects_; }

 private:
  Opener open_;
  std::string name_;
  double retryS_;
  std::function<void(const std::string&)> log_;
  std::unique_ptr<ToolDevice> inner_;
  DeviceSample last_;
  double nextTryS_ = 0.0;
  int reconnects_ = 0;
  bool everOpened_ = false;
};

}  // namespace ablate::devices
