#include "ablate/devices/safety.hpp"

#include <cmath>

#include "ablate/error.hpp"

namespace ablate::devices {

SafetyInterlock::SafetyInterlock(std::unique_ptr<ToolDevice> inner, SafetyConfig config, Logger log)
    : inner_(std::move(inner)), config_(config), logger_(std::move(log)) {
  ABLATE_CHECK(inner_ != nullptr);
  if (!(config_.staleAfterS > 0.0) || !std::isfinite(config_.staleAfterS)) {
    throw InputError("staleAfterS", "must be a positive number of seconds");
  }
}

void SafetyInterlock::log(double timeS, std::string message) {
  events_.push_back({timeS, std::move(message)});
  if (logger_) {
    logger_(events_.back());
  }
}

DeviceSample SafetyInterlock::poll(double timeS) {
  DeviceSample s = inner_->poll(timeS);
  const bool requested = s.state.energyOn;
  const double ageS = timeS - s.lastInputS;
  if (s.status == DeviceStatus::Ok && ageS > config_.staleAfterS) {
    s.status = DeviceStatus::Timeout;
  }
  const bool alive = s.status == DeviceStatus::Ok;
  if (!alive && alive_) {
    std::string why = s.status == DeviceStatus::Timeout
                          ? "timed out (no input for " + std::to_string(int(std::lround(ageS * 1000.0))) + " ms)"
                          : std::string(toString(s.status));
    log(timeS, std::string(energized_ ? "energy off: " : "device lost: ") + name() + " " + why);
    needRelease_ = true;
  } else if (alive && !alive_) {
    log(timeS, "device back: " + name() + (requested ? " (switch held: release and press again)" : ""));
  }
  alive_ = alive;
  if (alive && !requested) {
    needRelease_ = false;
  }
  s.state.energyOn = alive && requested && !needRelease_;
  energized_ = s.state.energyOn;
  return s;
}

}  // namespace ablate::devices
