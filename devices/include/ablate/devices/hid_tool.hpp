#pragma once
// From HID usages to the tool: the device role (pen, 6-DOF, pedal), known device quirks, the
// configurable mappings, and HidToolDevice, which turns any stream of raw reports (live hidapi,
// a hid-recorder file) into ToolDevice samples through one code path.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ablate/devices/device.hpp"
#include "ablate/devices/hid_descriptor.hpp"
#include "ablate/devices/hid_files.hpp"

namespace ablate::devices {

enum class DeviceRole : std::uint8_t { Unknown, Pen, SixDof, Pedal };
[[nodiscard]] std::string_view toString(DeviceRole r);

// Pen: digitizer/pen application collection (also Wacom's vendor digitizer page 0xff0d).
// 6-DOF: multi-axis controller collection. Pedal: a known foot-pedal VID:PID or a product name
// with "foot"/"pedal", or a device whose only inputs are buttons. Otherwise Unknown.
[[nodiscard]] DeviceRole inferRole(const ReportDescriptor& desc, const std::optional<DeviceIdentity>& id);

// Descriptor plus the quirks of known devices: decodes raw reports into standard usages.
class HidDecoder {
 public:
  HidDecoder(ReportDescriptor desc, std::optional<DeviceIdentity> id);
  // Descriptor usages, plus standard usages a quirk derives from vendor-defined bytes.
  [[nodiscard]] std::vector<UsageValue> decode(std::span<const std::uint8_t> report, const std::string& where) const;
  [[nodiscard]] const ReportDescriptor& descriptor() const { return desc_; }
  [[nodiscard]] const std::optional<DeviceIdentity>& identity() const { return id_; }
  [[nodiscard]] DeviceRole role() const { return role_; }

 private:
  ReportDescriptor desc_;
  std::optional<DeviceIdentity> id_;
  DeviceRole role_;
};

enum class PenPressureUse : std::uint8_t { None, Depth, Power };
enum class PenEnergySwitch : std::uint8_t { TipSwitch, BarrelSwitch, External };

// The pen moves the tip over a plane of the volume; tilt tilts the direction off the plane
// normal; pressure pushes the tip in along the direction (Depth) or sets the power (Power).
struct PenMapping {
  glm::dvec3 originMm{-100.0, -75.0, 0.0};  // world point at the tablet's logical (min X, min Y)
  glm::dvec3 xSpanMm{200.0, 0.0, 0.0};      // world displacement over the full X range
  glm::dvec3 ySpanMm{0.0, 150.0, 0.0};      // world displacement over the full Y range
  double maxTiltDeg = 60.0;                 // tilt at the logical extreme when no degree unit is given
  PenPressureUse pressure = PenPressureUse::Depth;
  double maxDepthMm = 40.0;                 // depth at full pressure (Depth)
  double powerW = 30.0;                     // power when pressure does not set it
  double maxPowerW = 60.0;                  // power at full pressure (Power)
  PenEnergySwitch energy = PenEnergySwitch::BarrelSwitch;
};

// Deflections are velocities: full scale moves maxSpeedMmPerS / turns maxRateDegPerS.
struct SixDofMapping {
  double maxSpeedMmPerS = 50.0;
  double maxRateDegPerS = 45.0;
  glm::dvec3 translationSign{1.0, 1.0, 1.0};  // device X/Y/Z to world x/y/z
  glm::dvec3 rotationSign{1.0, 1.0, 1.0};
  int energyButton = 1;                       // Button page usage that holds energy on (0: none)
  double powerW = 30.0;
};

// Any key or button held is the energy switch, as on an RF generator's foot switch.
struct PedalMapping {
  std::vector<std::uint32_t> switchUsages;  // empty: any keyboard key or button
};

struct ToolMapping {
  PenMapping pen;
  SixDofMapping sixDof;
  PedalMapping pedal;
  ToolState initial;  // pose before the first report (6-DOF integrates from here)
};

// Keeps the tool state of one device from its decoded reports.
class HidToolMapper {
 public:
  HidToolMapper(DeviceRole role, ToolMapping mapping);
  void apply(const std::vector<UsageValue>& values);
  // Integrates 6-DOF velocities up to timeS and returns the state (energyOn = switch held).
  ToolState advance(double timeS);

 private:
  DeviceRole role_;
  ToolMapping m_;
  ToolState state_;
  bool started_ = false;
  glm::dvec3 velocity_{0.0};  // 6-DOF, normalised deflection
  glm::dvec3 rate_{0.0};
  double depth_ = 0.0;
};

// Where raw reports come from: a live device, a file. take() hands over the reports stamped
// up to `timeS`; status() tells whether more can come.
class ReportSource {
 public:
  virtual ~ReportSource() = default;
  virtual std::vector<RawReport> take(double timeS) = 0;
  [[nodiscard]] virtual DeviceStatus status() const = 0;
  // True when reports are read from a device as they come (stamped on the wall clock).
  [[nodiscard]] virtual bool live() const { return false; }
};

// Reports of a hid-recorder file, replayed at their time stamps (plus `offsetS`).
class RecordedReportSource final : public ReportSource {
 public:
  explicit RecordedReportSource(std::vector<RawReport> reports, double offsetS = 0.0);
  std::vector<RawReport> take(double timeS) override;
  [[nodiscard]] DeviceStatus status() const override;

 private:
  std::vector<RawReport> reports_;
  std::size_t next_ = 0;
};

class HidToolDevice final : public ToolDevice {
 public:
  HidToolDevice(HidDecoder decoder, ToolMapping mapping, std::unique_ptr<ReportSource> source,
                std::string name);
  DeviceSample poll(double timeS) override;
  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] bool live() const override { return source_->live(); }
  [[nodiscard]] const HidDecoder& decoder() const { return decoder_; }
  // Reports that failed to decode (logged, skipped), e.g. a report ID the descriptor lacks.
  [[nodiscard]] std::size_t badReports() const { return badReports_; }

 private:
  HidDecoder decoder_;
  HidToolMapper mapper_;
  std::unique_ptr<ReportSource> source_;
  std::string name_;
  double lastInputS_ = 0.0;
  bool anyInput_ = false;
  std::size_t badReports_ = 0;
};

}  // namespace ablate::devices
