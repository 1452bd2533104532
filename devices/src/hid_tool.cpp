#include "ablate/devices/hid_tool.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <numbers>

#include "ablate/error.hpp"

namespace ablate::devices {
namespace {

constexpr std::uint16_t kGenericDesktop = 0x01, kKeyboard = 0x07, kButton = 0x09, kDigitizer = 0x0D,
                        kWacomDigitizer = 0xFF0D;
constexpr std::uint32_t kX = usage(kGenericDesktop, 0x30), kY = usage(kGenericDesktop, 0x31),
                        kZ = usage(kGenericDesktop, 0x32), kRx = usage(kGenericDesktop, 0x33),
                        kRy = usage(kGenericDesktop, 0x34), kRz = usage(kGenericDesktop, 0x35);
constexpr std::uint32_t kTipPressure = usage(kDigitizer, 0x30), kInRange = usage(kDigitizer, 0x32),
                        kInvert = usage(kDigitizer, 0x3C), kXTilt = usage(kDigitizer, 0x3D),
                        kYTilt = usage(kDigitizer, 0x3E), kTipSwitch = usage(kDigitizer, 0x42),
                        kBarrelSwitch = usage(kDigitizer, 0x44);
constexpr std::uint32_t kUnitDegrees = 0x14;  // English Rotation, degrees

struct KnownDevice {
  std::uint16_t vid, pid;
  DeviceRole role;
};
// Devices whose descriptor alone does not tell their role.
constexpr std::array kKnown = {
    KnownDevice{0x1a86, 0xe026, DeviceRole::Pedal},  // PCsensor/iKKEGOL FootSwitch (keyboard reports)
    KnownDevice{0x0c45, 0x7403, DeviceRole::Pedal},  // PCsensor FootSwitch (older)
    KnownDevice{0x05f3, 0x00ff, DeviceRole::Pedal},  // VEC Infinity IN-USB-2 pedal
};

bool isDigitizerApp(std::uint32_t app) {
  const auto page = usagePage(app);
  const auto id = app & 0xFFFFU;
  return (page == kDigitizer || page == kWacomDigitizer) && (id == 0x01 || id == 0x02);
}

// Wacom's vendor digitizer page mirrors the Digitizer page; X/Y sit at 0x130/0x131.
std::uint32_t normalizeUsage(std::uint32_t u) {
  if (usagePage(u) != kWacomDigitizer) {
    return u;
  }
  const auto id = static_cast<std::uint16_t>(u & 0xFFFFU);
  if (id == 0x130) {
    return kX;
  }
  if (id == 0x131) {
    return kY;
  }
  return usage(kDigitizer, id);
}

double normalized(const UsageValue& v) {  // 0..1 over the logical range
  const double span = double(v.logicalMax) - double(v.logicalMin);
  return span == 0.0 ? 0.0 : std::clamp((double(v.value) - double(v.logicalMin)) / span, 0.0, 1.0);
}
double centred(const UsageValue& v) {  // -1..1, 0 at logical 0 (symmetric axes)
  const double scale = std::max(std::abs(double(v.logicalMin)), std::abs(double(v.logicalMax)));
  return scale == 0.0 ? 0.0 : std::clamp(double(v.value) / scale, -1.0, 1.0);
}

}  // namespace

std::string_view toString(DeviceRole r) {
  switch (r) {
    case DeviceRole::Pen: return "pen";
    case DeviceRole::SixDof: return "6-DOF";
    case DeviceRole::Pedal: return "pedal";
    case DeviceRole::Unknown: break;
  }
  return "unknown";
}

DeviceRole inferRole(const ReportDescriptor& desc, const std::optional<DeviceIdentity>& id) {
  if (id) {
    for (const auto& k : kKnown) {
      if (k.vid == id->vendorId && k.pid == id->productId) {
        return k.role;
      }
    }
  }
  const auto apps = desc.applications();
  if (std::any_of(apps.begin(), apps.end(), isDigitizerApp)) {
    return DeviceRole::Pen;
  }
  if (std::find(apps.begin(), apps.end(), usage(kGenericDesktop, 0x08)) != apps.end()) {
    return DeviceRole::SixDof;
  }
  if (id) {
    std::string p = id->product;
    std::transform(p.begin(), p.end(), p.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (p.find("foot") != std::string::npos || p.find("pedal") != std::string::npos) {
      return DeviceRole::Pedal;
    }
  }
  // Only buttons as inputs (no axes, no keys): a pedal or a button box.
  bool anyButton = false, anyOther = false;
  for (const auto& f : desc.fields) {
    if (f.kind != ReportKind::Input || f.isConstant()) {
      continue;
    }
    for (const auto u : f.usages) {
      (usagePage(u) == kButton ? anyButton : anyOther) = true;
    }
  }
  if (anyButton && !anyOther) {
    return DeviceRole::Pedal;
  }
  return DeviceRole::Unknown;
}

HidDecoder::HidDecoder(ReportDescriptor desc, std::optional<DeviceIdentity> id)
    : desc_(std::move(desc)), id_(std::move(id)), role_(inferRole(desc_, id_)) {}

std::vector<UsageValue> HidDecoder::decode(std::span<const std::uint8_t> report, const std::string& where) const {
  auto values = decodeInputReport(desc_, report, where);
  // Wacom Graphire Bluetooth (056a:0081): report 3 is declared as 7 vendor bytes; the layout is
  // the one Linux's hid-wacom reads (flags, X le16, Y le16, pressure low byte).
  if (id_ && id_->vendorId == 0x056a && id_->productId == 0x0081 && report.size() >= 8 && report[0] == 3) {
    const std::uint8_t flags = report[1];
    const int tool = (flags >> 5) & 3;  // 0 pen, 1 eraser, 2/3 mouse
    const bool prox = (flags & 0x10) != 0 && tool < 2;
    auto add = [&](std::uint32_t u, std::int32_t v, std::int32_t lo, std::int32_t hi) {
      UsageValue uv;
      uv.usage = u;
      uv.value = v;
      uv.physical = v;
      uv.logicalMin = lo;
      uv.logicalMax = hi;
      uv.application = usage(kDigitizer, 0x02);
      uv.reportId = 3;
      values.push_back(uv);
    };
    add(kInRange, prox ? 1 : 0, 0, 1);
    if (prox) {
      add(kX, report[2] | (report[3] << 8), 0, 16704);
      add(kY, report[4] | (report[5] << 8), 0, 12064);
      add(kTipPressure, report[6] | ((flags & 0x08) << 5), 0, 511);
      add(kTipSwitch, flags & 0x01, 0, 1);
      add(kBarrelSwitch, (flags >> 1) & 1, 0, 1);
      add(kInvert, tool == 1 ? 1 : 0, 0, 1);
    }
  }
  return values;
}

HidToolMapper::HidToolMapper(DeviceRole role, ToolMapping mapping)
    : role_(role), m_(std::move(mapping)), state_(m_.initial) {
  state_.energyOn = false;
  if (role_ == DeviceRole::Pen) {
    state_.powerW = m_.pen.powerW;
  }
  if (role_ == DeviceRole::SixDof) {
    state_.powerW = m_.sixDof.powerW;
  }
}

void HidToolMapper::apply(const std::vector<UsageValue>& values) {
  switch (role_) {
    case DeviceRole::Pen: {
      std::optional<double> x, y, pressure;
      double tiltX = 0.0, tiltY = 0.0;
      std::optional<bool> tip, barrel, inRange;
      for (const auto& v : values) {
        if (!isDigitizerApp(v.application)) {
          continue;  // touch screens and mice of the same device
        }
        const std::uint32_t u = normalizeUsage(v.usage);
        const auto tilt = [&](const UsageValue& t) {
          return t.unit == kUnitDegrees ? t.physical : centred(t) * m_.pen.maxTiltDeg;
        };
        if (u == kX) {
          x = normalized(v);
        } else if (u == kY) {
          y = normalized(v);
        } else if (u == kTipPressure) {
          pressure = normalized(v);
        } else if (u == kXTilt) {
          tiltX = tilt(v);
        } else if (u == kYTilt) {
          tiltY = tilt(v);
        } else if (u == kTipSwitch) {
          tip = v.value != 0;
        } else if (u == kBarrelSwitch) {
          barrel = v.value != 0;
        } else if (u == kInRange) {
          inRange = v.value != 0;
        }
      }
      if (!x && !y && !inRange) {
        return;  // not a pen report (e.g. the device's mouse collection)
      }
      if (inRange && !*inRange) {        // lifted: the pose stays, the switch opens
        state_.energyOn = false;
        return;
      }
      const glm::dvec3 u = m_.pen.xSpanMm, w = m_.pen.ySpanMm;
      const glm::dvec3 normal = glm::normalize(glm::cross(u, w));
      const double d2r = std::numbers::pi / 180.0;
      const glm::dvec3 dir = glm::normalize(normal + std::tan(tiltX * d2r) * glm::normalize(u) +
                                            std::tan(tiltY * d2r) * glm::normalize(w));
      const double p = pressure.value_or(0.0);
      if (m_.pen.pressure == PenPressureUse::Depth) {
        depth_ = p * m_.pen.maxDepthMm;
      }
      if (m_.pen.pressure == PenPressureUse::Power) {
        state_.powerW = p * m_.pen.maxPowerW;
      }
      const glm::dvec3 onPlane = m_.pen.originMm + u * x.value_or(0.0) + w * y.value_or(0.0);
      state_.tipMm = onPlane + dir * depth_;
      state_.orientation = orientationFromDirection(dir);
      state_.buttons = (tip.value_or(false) ? 1U : 0U) | (barrel.value_or(false) ? 2U : 0U);
      switch (m_.pen.energy) {
        case PenEnergySwitch::TipSwitch: state_.energyOn = tip.value_or(false); break;
        case PenEnergySwitch::BarrelSwitch: state_.energyOn = barrel.value_or(false); break;
        case PenEnergySwitch::External: state_.energyOn = false; break;
      }
      break;
    }
    case DeviceRole::SixDof: {
      bool buttonsSeen = false;
      std::uint32_t buttons = 0;
      for (const auto& v : values) {
        const double c = centred(v);
        if (v.usage == kX) {
          velocity_.x = c;
        } else if (v.usage == kY) {
          velocity_.y = c;
        } else if (v.usage == kZ) {
          velocity_.z = c;
        } else if (v.usage == kRx) {
          rate_.x = c;
        } else if (v.usage == kRy) {
          rate_.y = c;
        } else if (v.usage == kRz) {
          rate_.z = c;
        } else if (usagePage(v.usage) == kButton) {
          buttonsSeen = true;
          const auto b = v.usage & 0xFFFFU;
          if (v.value != 0 && b >= 1 && b <= 32) {
            buttons |= 1U << (b - 1);
          }
        }
      }
      if (buttonsSeen) {
        state_.buttons = buttons;
        const int eb = m_.sixDof.energyButton;
        state_.energyOn = eb >= 1 && eb <= 32 && ((buttons >> (eb - 1)) & 1U) != 0;
      }
      break;
    }
    case DeviceRole::Pedal: {
      bool held = false;
      for (const auto& v : values) {
        if (v.value == 0) {
          continue;
        }
        const auto& sw = m_.pedal.switchUsages;
        if (sw.empty() ? (usagePage(v.usage) == kKeyboard || usagePage(v.usage) == kButton)
                       : std::find(sw.begin(), sw.end(), v.usage) != sw.end()) {
          held = true;
        }
      }
      state_.energyOn = held;
      state_.buttons = held ? 1U : 0U;
      break;
    }
    case DeviceRole::Unknown: break;
  }
}

ToolState HidToolMapper::advance(double timeS) {
  if (started_ && role_ == DeviceRole::SixDof) {
    const double dt = timeS - state_.timeS;
    if (dt > 0.0) {
      state_.tipMm += m_.sixDof.translationSign * velocity_ * (m_.sixDof.maxSpeedMmPerS * dt);
      const glm::dvec3 w = m_.sixDof.rotationSign * rate_ * (m_.sixDof.maxRateDegPerS * std::numbers::pi / 180.0);
      const double rate = glm::length(w);
      if (rate > 0.0) {
        state_.orientation =
            glm::normalize(glm::angleAxis(rate * dt, w / rate) * state_.orientation);
      }
    }
  }
  started_ = true;
  state_.timeS = timeS;
  return state_;
}

RecordedReportSource::RecordedReportSource(std::vector<RawReport> reports, double offsetS)
    : reports_(std::move(reports)) {
  for (auto& r : reports_) {
    r.timeS += offsetS;
  }
}

std::vector<RawReport> RecordedReportSource::take(double timeS) {
  std::vector<RawReport> out;
  while (next_ < reports_.size() && reports_[next_].timeS <= timeS) {
    out.push_back(reports_[next_++]);
  }
  return out;
}

DeviceStatus RecordedReportSource::status() const {
  return next_ < reports_.size() ? DeviceStatus::Ok : DeviceStatus::Ended;
}

HidToolDevice::HidToolDevice(HidDecoder decoder, ToolMapping mapping, std::unique_ptr<ReportSource> source,
                             std::string name)
    : decoder_(std::move(decoder)),
      mapper_(decoder_.role(), std::move(mapping)),
      source_(std::move(source)),
      name_(std::move(name)) {
  ABLATE_CHECK(source_ != nullptr);
}

DeviceSample HidToolDevice::poll(double timeS) {
  DeviceSample s;
  s.reports = source_->take(timeS);
  for (const auto& r : s.reports) {
    try {
      mapper_.apply(decoder_.decode(r.bytes, name_));
    } catch (const InputError&) {
      ++badReports_;  // one bad report must not stop a live session; the count is reported
    }
    lastInputS_ = r.timeS;
    anyInput_ = true;
  }
  if (!anyInput_) {
    lastInputS_ = timeS;  // not stale before the first report arrives
  }
  s.state = mapper_.advance(timeS);
  s.status = source_->status();
  s.lastInputS = lastInputS_;
  return s;
}

}  // namespace ablate::devices
