// Every HID mapping against hand-computed values: pen tilt -> direction, pressure -> depth,
// pressure -> power, each pen energy switch, 6-DOF translation and rotation with their signs
// and energy button, a pedal's switch usages. Synthetic decoded reports (UsageValue), so each
// expected number follows from the mapping's documented formula and nothing else.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "ablate/devices/hid_descriptor.hpp"
#include "ablate/devices/hid_tool.hpp"

using namespace ablate::devices;
using ablate::ToolState;

namespace {

constexpr std::uint32_t kPenApp = usage(0x0D, 0x02);  // Digitizer / Pen
constexpr double kDegToRad = std::numbers::pi / 180.0;

UsageValue value(std::uint32_t u, std::int32_t v, std::int32_t lo, std::int32_t hi,
                 std::uint32_t app = kPenApp) {
  UsageValue uv;
  uv.usage = u;
  uv.value = v;
  uv.physical = v;
  uv.logicalMin = lo;
  uv.logicalMax = hi;
  uv.application = app;
  return uv;
}
UsageValue degrees(std::uint32_t u, double deg) {
  UsageValue uv = value(u, std::int32_t(deg), -90, 90);
  uv.physical = deg;
  uv.unit = 0x14;  // English Rotation, degrees
  return uv;
}

// A pen report: in range, at logical (x, y) of 0..16000 × 0..12000, pressure of 0..1000.
std::vector<UsageValue> penReport(int x, int y, int pressure, bool tip, bool barrel) {
  return {value(usage(0x0D, 0x32), 1, 0, 1),         value(usage(0x01, 0x30), x, 0, 16000),
          value(usage(0x01, 0x31), y, 0, 12000),     value(usage(0x0D, 0x30), pressure, 0, 1000),
          value(usage(0x0D, 0x42), tip ? 1 : 0, 0, 1), value(usage(0x0D, 0x44), barrel ? 1 : 0, 0, 1)};
}

void expectVec(const glm::dvec3& got, const glm::dvec3& want, double tol = 1e-12) {
  EXPECT_NEAR(got.x, want.x, tol) << "x";
  EXPECT_NEAR(got.y, want.y, tol) << "y";
  EXPECT_NEAR(got.z, want.z, tol) << "z";
}

ToolState penState(const PenMapping& pen, const std::vector<UsageValue>& report) {
  ToolMapping m;
  m.pen = pen;
  HidToolMapper mapper(DeviceRole::Pen, m);
  mapper.apply(report);
  return mapper.advance(0.0);
}

}  // namespace

// Default plane: origin (−100, −75, 0) mm, x over 200 mm, y over 150 mm, normal +z.
TEST(PenMapping, PositionFollowsThePlaneAndPressurePushesTheTipInAlongTheDirection) {
  PenMapping pen;  // pressure -> depth, 40 mm at full pressure
  const ToolState s = penState(pen, penReport(4000, 9000, 250, false, false));
  // x: −100 + 200·4000/16000 = −50; y: −75 + 150·9000/12000 = 37.5; depth 40·0.25 = 10 along +z.
  expectVec(s.tipMm, {-50.0, 37.5, 10.0});
  expectVec(s.direction(), {0.0, 0.0, 1.0});
  EXPECT_DOUBLE_EQ(s.powerW, 30.0);  // pen.powerW: pressure does not set it
}

TEST(PenMapping, TiltInDegreesTiltsTheDirectionOffTheNormal) {
  PenMapping pen;
  std::vector<UsageValue> r = penReport(8000, 6000, 500, false, false);
  r.push_back(degrees(usage(0x0D, 0x3D), 30.0));   // X tilt
  r.push_back(degrees(usage(0x0D, 0x3E), -45.0));  // Y tilt
  const ToolState s = penState(pen, r);
  // normal + tan(30°)·x̂ + tan(−45°)·ŷ = (1/√3, −1, 1), normalised.
  const glm::dvec3 d = glm::normalize(glm::dvec3(1.0 / std::sqrt(3.0), -1.0, 1.0));
  expectVec(s.direction(), d);
  // Centre of the plane (0, 0, 0) plus 20 mm (half pressure) along the tilted direction.
  expectVec(s.tipMm, 20.0 * d);
}

TEST(PenMapping, TiltWithoutUnitScalesItsLogicalRangeToMaxTiltDeg) {
  PenMapping pen;
  pen.maxTiltDeg = 60.0;
  std::vector<UsageValue> r = penReport(8000, 6000, 0, false, false);
  r.push_back(value(usage(0x0D, 0x3D), -64, -127, 127));  // −64/127 of 60°
  const ToolState s = penState(pen, r);
  const double deg = -64.0 / 127.0 * 60.0;
  expectVec(s.direction(), glm::normalize(glm::dvec3(std::tan(deg * kDegToRad), 0.0, 1.0)));
  expectVec(s.tipMm, {0.0, 0.0, 0.0});  // no pressure: on the plane
}

TEST(PenMapping, PressureSetsThePowerWhenMappedToPower) {
  PenMapping pen;
  pen.pressure = PenPressureUse::Power;
  pen.maxPowerW = 80.0;
  const ToolState s = penState(pen, penReport(0, 12000, 750, false, true));
  EXPECT_DOUBLE_EQ(s.powerW, 80.0 * 0.75);
  expectVec(s.tipMm, {-100.0, 75.0, 0.0});  // no depth: the pressure went to the power
}

TEST(PenMapping, EachEnergySwitchSourceDecidesAlone) {
  struct Case {
    PenEnergySwitch source;
    bool tip, barrel, energyOn;
  };
  const Case cases[] = {
      {PenEnergySwitch::BarrelSwitch, true, false, false},  // the default: the tip does not fire
      {PenEnergySwitch::BarrelSwitch, false, true, true},
      {PenEnergySwitch::TipSwitch, true, false, true},
      {PenEnergySwitch::TipSwitch, false, true, false},
      {PenEnergySwitch::External, true, true, false},  // a pedal decides, never the pen
  };
  EXPECT_EQ(PenMapping{}.energy, PenEnergySwitch::BarrelSwitch);
  for (const Case& c : cases) {
    PenMapping pen;
    pen.energy = c.source;
    const ToolState s = penState(pen, penReport(100, 100, 10, c.tip, c.barrel));
    EXPECT_EQ(s.energyOn, c.energyOn) << int(c.source) << " tip " << c.tip << " barrel " << c.barrel;
    EXPECT_EQ(s.buttons, (c.tip ? 1U : 0U) | (c.barrel ? 2U : 0U));  // raw bits either way
  }
}

TEST(PenMapping, LiftingThePenOpensTheSwitchAndKeepsThePose) {
  ToolMapping m;
  HidToolMapper mapper(DeviceRole::Pen, m);
  mapper.apply(penReport(4000, 9000, 250, false, true));
  const ToolState down = mapper.advance(0.0);
  ASSERT_TRUE(down.energyOn);
  mapper.apply({value(usage(0x0D, 0x32), 0, 0, 1)});  // out of range
  const ToolState up = mapper.advance(0.1);
  EXPECT_FALSE(up.energyOn);
  expectVec(up.tipMm, down.tipMm, 0.0);
  // A report of another collection (the tablet's mouse) changes nothing.
  mapper.apply({value(usage(0x01, 0x30), 16000, 0, 16000, usage(0x01, 0x02))});
  expectVec(mapper.advance(0.2).tipMm, down.tipMm, 0.0);
}

TEST(SixDofMapping, DeflectionsIntegrateAsVelocitiesWithTheConfiguredSigns) {
  ToolMapping m;
  m.sixDof.maxSpeedMmPerS = 50.0;
  m.sixDof.maxRateDegPerS = 45.0;
  m.sixDof.translationSign = {-1.0, 1.0, -1.0};
  m.sixDof.rotationSign = {1.0, 1.0, -1.0};
  m.initial.tipMm = {10.0, 20.0, 30.0};
  HidToolMapper mapper(DeviceRole::SixDof, m);
  const std::uint32_t app = usage(0x01, 0x08);
  (void)mapper.advance(0.0);
  // X half right, Y a quarter back, Z full down; Rz full: ±350 logical.
  mapper.apply({value(usage(0x01, 0x30), 175, -350, 350, app), value(usage(0x01, 0x31), -87, -350, 350, app),
                value(usage(0x01, 0x32), 350, -350, 350, app), value(usage(0x01, 0x35), 350, -350, 350, app)});
  const ToolState s = mapper.advance(2.0);
  // tip += sign·deflection·50 mm/s·2 s.
  expectVec(s.tipMm, {10.0 - 0.5 * 100.0, 20.0 + (-87.0 / 350.0) * 100.0, 30.0 - 100.0});
  // Rz full at 45°/s for 2 s with sign −1: 90° about −z.
  EXPECT_NEAR(glm::degrees(glm::angle(s.orientation)), 90.0, 1e-9);
  expectVec(glm::axis(s.orientation), {0.0, 0.0, -1.0});
  expectVec(s.orientation * glm::dvec3(1.0, 0.0, 0.0), {0.0, -1.0, 0.0});
  // Released to 0: the pose stays where it was.
  mapper.apply({value(usage(0x01, 0x30), 0, -350, 350, app), value(usage(0x01, 0x31), 0, -350, 350, app),
                value(usage(0x01, 0x32), 0, -350, 350, app), value(usage(0x01, 0x35), 0, -350, 350, app)});
  const ToolState still = mapper.advance(5.0);
  expectVec(still.tipMm, s.tipMm, 0.0);
  EXPECT_EQ(still.orientation, s.orientation);
  EXPECT_DOUBLE_EQ(still.powerW, 30.0);  // sixDof.powerW
}

TEST(SixDofMapping, RotationSignFlipsEachAxis) {
  for (const double sign : {1.0, -1.0}) {
    ToolMapping m;
    m.sixDof.rotationSign = {sign, 1.0, 1.0};
    HidToolMapper mapper(DeviceRole::SixDof, m);
    (void)mapper.advance(0.0);
    mapper.apply({value(usage(0x01, 0x33), -350, -350, 350, usage(0x01, 0x08))});  // Rx full negative
    const ToolState s = mapper.advance(1.0);  // 45° about −sign·x
    EXPECT_NEAR(glm::degrees(glm::angle(s.orientation)), 45.0, 1e-9);
    expectVec(glm::axis(s.orientation), {-sign, 0.0, 0.0});
  }
}

TEST(SixDofMapping, TheEnergyButtonAloneSwitchesEnergy) {
  const std::uint32_t app = usage(0x01, 0x08);
  for (const int energyButton : {0, 1, 2}) {
    ToolMapping m;
    m.sixDof.energyButton = energyButton;
    HidToolMapper mapper(DeviceRole::SixDof, m);
    mapper.apply({value(usage(0x09, 1), 1, 0, 1, app), value(usage(0x09, 2), 0, 0, 1, app)});
    const ToolState s = mapper.advance(0.0);
    EXPECT_EQ(s.buttons, 1U);
    EXPECT_EQ(s.energyOn, energyButton == 1) << energyButton;
    // An axis-only report leaves the buttons as they were.
    mapper.apply({value(usage(0x01, 0x30), 10, -350, 350, app)});
    EXPECT_EQ(mapper.advance(0.1).energyOn, energyButton == 1) << energyButton;
  }
}

TEST(PedalMapping, AnyKeyOrButtonByDefaultOnlyTheListedUsagesWhenGiven) {
  const UsageValue keyB = value(usage(0x07, 0x05), 1, 0, 1, usage(0x01, 0x06));
  const UsageValue button1 = value(usage(0x09, 1), 1, 0, 1, usage(0x01, 0x06));
  const UsageValue button2 = value(usage(0x09, 2), 1, 0, 1, usage(0x01, 0x06));
  const UsageValue released = value(usage(0x09, 2), 0, 0, 1, usage(0x01, 0x06));
  const UsageValue axis = value(usage(0x01, 0x30), 5, 0, 255, usage(0x01, 0x06));
  const auto held = [](const std::vector<std::uint32_t>& switchUsages, const std::vector<UsageValue>& r) {
    ToolMapping m;
    m.pedal.switchUsages = switchUsages;
    HidToolMapper mapper(DeviceRole::Pedal, m);
    mapper.apply(r);
    const ToolState s = mapper.advance(0.0);
    EXPECT_EQ(s.buttons, s.energyOn ? 1U : 0U);
    return s.energyOn;
  };
  EXPECT_TRUE(held({}, {keyB}));
  EXPECT_TRUE(held({}, {button2}));
  EXPECT_FALSE(held({}, {released}));
  EXPECT_FALSE(held({}, {axis}));  // not a key or a button
  EXPECT_FALSE(held({usage(0x09, 2)}, {keyB, button1}));
  EXPECT_TRUE(held({usage(0x09, 2)}, {button1, button2}));
  EXPECT_FALSE(held({usage(0x09, 2)}, {released}));
  EXPECT_TRUE(held({usage(0x07, 0x05)}, {keyB}));
}
