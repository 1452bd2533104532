#include "ablate/devices/reconnect.hpp"

#include "ablate/error.hpp"

namespace ablate::devices {

ReconnectingDevice::ReconnectingDevice(Opener open, std::unique_ptr<ToolDevice> first,
                                       std::string name, double retryS,
                                       std::function<void(const std::string&)> log)
    : open_(std::move(open)),
      name_(std::move(name)),
      retryS_(retryS),
      log_(std::move(log)),
      inner_(std::move(first)),
      everOpened_(inner_ != nullptr) {
  last_.status = DeviceStatus::Disconnected;
}

DeviceSample ReconnectingDevice::poll(double timeS) {
  if (!inner_ && timeS >= nextTryS_) {
    try {
      inner_ = open_();
      if (everOpened_) {
        ++reconnects_;
        if (log_) {
          log_(name_ + " is back (energy needs a fresh press)");
        }
      }
      everOpened_ = true;
    } catch (const InputError&) {
      nextTryS_ = timeS + retryS_;  // not there yet
    }
  }
  if (inner_) {
    DeviceSample s = inner_->poll(timeS);
    if (s.status != DeviceStatus::Disconnected) {
      last_ = s;
      return s;
    }
    inner_.reset();  // gone: drop it and try again later
    nextTryS_ = timeS + retryS_;
  }
  DeviceSample s = last_;
  s.status = DeviceStatus::Disconnected;
  s.state.energyOn = false;
  s.state.timeS = timeS;
  s.reports.clear();
  return s;
}

}  // namespace ablate::devices
