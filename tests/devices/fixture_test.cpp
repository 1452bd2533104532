// Real HID descriptors and recorded reports from ../shared/data/hid (label shared-data).
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <optional>

#include "ablate/devices/hid_descriptor.hpp"
#include "ablate/devices/hid_files.hpp"
#include "ablate/devices/hid_live.hpp"
#include "ablate/devices/hid_tool.hpp"
#include "ablate/devices/open.hpp"
#include "ablate/error.hpp"
#include "ablate/devices/safety.hpp"
#include "shared_data.hpp"

using namespace ablate::devices;
using ablate::testing::sharedPath;

namespace {

struct Fixture {
  const char* file;
  std::uint16_t vid, pid;
  DeviceRole role;
};
// Roles as the folders' NOTE.md describe the devices.
const Fixture kFixtures[] = {
    {"3dconnexion_spacenavigator_046d_c626/descriptor.bin", 0x046d, 0xc626, DeviceRole::SixDof},
    {"elan_i2c_pen_04f3_2a49_hidtools/descriptor.bin", 0x04f3, 0x2a49, DeviceRole::Pen},
    {"goodix_usi_pen_27c6_0e00_hidtools/descriptor.bin", 0x27c6, 0x0e00, DeviceRole::Pen},
    {"pcsensor_footswitch_1a86_e026/descriptor_if0.bin", 0x1a86, 0xe026, DeviceRole::Pedal},
    {"pcsensor_footswitch_1a86_e026/descriptor_if1.bin", 0x1a86, 0xe026, DeviceRole::Pedal},
    {"wacom_pen_tablet_056a_0081/descriptor.bin", 0x056a, 0x0081, DeviceRole::Pen},
    {"wacom_pth460_v105_hidtools/descriptor.bin", 0x056a, 0x0000, DeviceRole::Pen},
    {"wacom_pth660_v145_hidtools/descriptor.bin", 0x056a, 0x0000, DeviceRole::Pen},
    {"wacom_pth860_v145_hidtools/descriptor.bin", 0x056a, 0x0000, DeviceRole::Pen},
};

std::filesystem::path hid(const std::string& rel) { return sharedPath("data/hid/" + rel); }

std::optional<UsageValue> find(const std::vector<UsageValue>& v, std::uint32_t u) {
  for (const auto& x : v) {
    if (x.usage == u) {
      return x;
    }
  }
  return std::nullopt;
}

}  // namespace

TEST(HidFixtures, EveryDescriptorParsesAndGetsItsRole) {
  ABLATE_REQUIRE_SHARED("data/hid");
  for (const auto& f : kFixtures) {
    SCOPED_TRACE(f.file);
    const auto bin = readDescriptorFile(hid(f.file));
    // The hex text twin holds the same bytes.
    std::string hexFile = f.file;
    hexFile.replace(hexFile.rfind(".bin"), 4, ".hex");
    EXPECT_EQ(readDescriptorFile(hid(hexFile)), bin);
    const auto desc = parseReportDescriptor(bin, f.file);
    EXPECT_FALSE(desc.fields.empty());
    EXPECT_EQ(inferRole(desc, DeviceIdentity{f.vid, f.pid, ""}), f.role);
  }
}

TEST(HidFixtures, PedalKeyboardInterfaceNeedsItsIdentity) {
  ABLATE_REQUIRE_SHARED("data/hid");
  // Without VID:PID the pedal's interface 0 is a keyboard like any other: not guessed a pedal.
  const auto desc = parseReportDescriptor(readDescriptorFile(hid("pcsensor_footswitch_1a86_e026/descriptor_if0.bin")), "if0");
  EXPECT_EQ(inferRole(desc, std::nullopt), DeviceRole::Unknown);
  EXPECT_EQ(inferRole(desc, DeviceIdentity{0x1234, 0x5678, "USB FootSwitch"}), DeviceRole::Pedal);
}

TEST(HidFixtures, WacomTabletRecordingDecodesInsideRangesWithTipConsistentWithPressure) {
  ABLATE_REQUIRE_SHARED("data/hid/wacom_pen_tablet_056a_0081");
  const auto rec = readHidRecorder(hid("wacom_pen_tablet_056a_0081/recording.hid"));
  ASSERT_TRUE(rec.identity.has_value());
  EXPECT_EQ(rec.identity->vendorId, 0x056a);
  EXPECT_EQ(rec.identity->productId, 0x0081);
  EXPECT_EQ(rec.descriptor, readDescriptorFile(hid("wacom_pen_tablet_056a_0081/descriptor.bin")));
  ASSERT_EQ(rec.reports.size(), 1273U);
  const HidDecoder dec(parseReportDescriptor(rec.descriptor, "wacom"), rec.identity);
  EXPECT_EQ(dec.role(), DeviceRole::Pen);
  int pen = 0, touching = 0, pressedWithoutTip = 0;
  for (const auto& r : rec.reports) {
    const auto v = dec.decode(r.bytes, "wacom");
    // The descriptor's own field: 7 vendor bytes, each within 0..255.
    int vendor = 0;
    for (const auto& u : v) {
      if (usagePage(u.usage) == 0xFF00) {
        ++vendor;
        EXPECT_GE(u.value, u.logicalMin);
        EXPECT_LE(u.value, u.logicalMax);
      }
    }
    EXPECT_EQ(vendor, 7);
    const auto inRange = find(v, usage(0x0D, 0x32));
    ASSERT_TRUE(inRange.has_value());
    if (inRange->value == 0) {
      continue;
    }
    ++pen;
    for (const std::uint32_t u : {usage(1, 0x30), usage(1, 0x31), usage(0x0D, 0x30)}) {
      const auto x = find(v, u);
      ASSERT_TRUE(x.has_value());
      EXPECT_GE(x->value, x->logicalMin);
      EXPECT_LE(x->value, x->logicalMax);
    }
    const bool tip = find(v, usage(0x0D, 0x42))->value != 0;
    const int pressure = find(v, usage(0x0D, 0x30))->value;
    if (tip) {
      ++touching;
      EXPECT_GT(pressure, 0) << "tip switch with zero pressure at t=" << r.timeS;
    } else if (pressure > 0) {
      ++pressedWithoutTip;
      EXPECT_LT(pressure, 32) << "hard pressure without tip switch at t=" << r.timeS;
    }
  }
  EXPECT_GT(pen, 600);       // the pen is in range for most of the recording...
  EXPECT_GT(touching, 50);   // ...and touches for part of it
  EXPECT_LE(pressedWithoutTip, 2);
}

TEST(HidFixtures, WacomRecordingDrivesThePenAcrossThePlane) {
  ABLATE_REQUIRE_SHARED("data/hid/wacom_pen_tablet_056a_0081");
  const auto rec = readHidRecorder(hid("wacom_pen_tablet_056a_0081/recording.hid"));
  ToolMapping m;
  m.pen.energy = PenEnergySwitch::TipSwitch;
  HidToolDevice dev(HidDecoder(parseReportDescriptor(rec.descriptor, "wacom"), rec.identity), m,
                    std::make_unique<RecordedReportSource>(rec.reports), "wacom");
  const double last = rec.reports.back().timeS;
  int energized = 0;
  for (double t = 0.0; t <= last; t += 0.01) {
    const auto s = dev.poll(t);
    EXPECT_EQ(dev.badReports(), 0U);
    // The tip stays over the configured plane box, pushed in at most maxDepthMm.
    EXPECT_GE(s.state.tipMm.x, m.pen.originMm.x - m.pen.maxDepthMm);
    EXPECT_LE(s.state.tipMm.x, m.pen.originMm.x + m.pen.xSpanMm.x + m.pen.maxDepthMm);
    EXPECT_GE(s.state.tipMm.y, m.pen.originMm.y - m.pen.maxDepthMm);
    EXPECT_LE(s.state.tipMm.y, m.pen.originMm.y + m.pen.ySpanMm.y + m.pen.maxDepthMm);
    EXPECT_GE(s.state.tipMm.z, m.pen.originMm.z - 1e-9);
    EXPECT_LE(s.state.tipMm.z, m.pen.originMm.z + m.pen.maxDepthMm + 1e-9);
    energized += s.state.energyOn ? 1 : 0;
  }
  EXPECT_GT(energized, 0);
}

TEST(HidFixtures, FootPedalPressSwitchesEnergyOnAndReleaseOff) {
  ABLATE_REQUIRE_SHARED("data/hid/pcsensor_footswitch_1a86_e026");
  const auto rec = readHidRecorder(hid("pcsensor_footswitch_1a86_e026/reports.txt"));
  ASSERT_EQ(rec.reports.size(), 2U);
  const HidDecoder dec(parseReportDescriptor(readDescriptorFile(hid("pcsensor_footswitch_1a86_e026/descriptor_if0.bin")), "if0"),
                       DeviceIdentity{0x1a86, 0xe026, ""});
  ASSERT_EQ(dec.role(), DeviceRole::Pedal);
  const auto press = dec.decode(rec.reports[0].bytes, "press");
  EXPECT_TRUE(find(press, usage(7, 0x05)).has_value());  // keyboard "b"
  // Press and release one poll apart (the file stamps both at ~0 s).
  std::vector<RawReport> timed = rec.reports;
  timed[0].timeS = 0.10;
  timed[1].timeS = 0.20;
  SafetyInterlock dev(std::make_unique<HidToolDevice>(dec, ToolMapping{}, std::make_unique<RecordedReportSource>(timed),
                                                      "pedal"),
                      SafetyConfig{10.0});
  EXPECT_FALSE(dev.poll(0.05).state.energyOn);
  EXPECT_TRUE(dev.poll(0.15).state.energyOn);
  EXPECT_FALSE(dev.poll(0.25).state.energyOn);
}

TEST(HidFixtures, SpaceNavigatorSamplesDecodeToTheRightAxes) {
  ABLATE_REQUIRE_SHARED("data/hid/3dconnexion_spacenavigator_046d_c626");
  const auto rec = readHidRecorder(hid("3dconnexion_spacenavigator_046d_c626/reports.txt"));
  ASSERT_EQ(rec.reports.size(), 7U);
  const HidDecoder dec(parseReportDescriptor(readDescriptorFile(hid("3dconnexion_spacenavigator_046d_c626/descriptor.bin")), "sn"),
                       DeviceIdentity{0x046d, 0xc626, ""});
  ASSERT_EQ(dec.role(), DeviceRole::SixDof);
  const auto t = dec.decode(rec.reports[0].bytes, "r1");
  for (const std::uint16_t a : {std::uint16_t{0x30}, std::uint16_t{0x31}, std::uint16_t{0x32}}) {
    const auto v = find(t, usage(1, a));
    ASSERT_TRUE(v.has_value());
    EXPECT_EQ(v->value, 0);
    EXPECT_EQ(v->logicalMin, -350);
    EXPECT_EQ(v->logicalMax, 350);
  }
  const auto r = dec.decode(rec.reports[1].bytes, "r2");  // 02 00 00 e2 ff 00 00
  ASSERT_TRUE(find(r, usage(1, 0x33)) && find(r, usage(1, 0x34)) && find(r, usage(1, 0x35)));
  EXPECT_EQ(find(r, usage(1, 0x33))->value, 0);
  EXPECT_EQ(find(r, usage(1, 0x34))->value, -30);
  EXPECT_EQ(find(r, usage(1, 0x35))->value, 0);
  EXPECT_FALSE(find(r, usage(1, 0x30)).has_value());  // rotation report carries no translation
  const std::map<std::size_t, std::pair<int, int>> buttons = {{2, {1, 0}}, {3, {0, 0}}, {4, {0, 1}}, {6, {1, 1}}};
  for (const auto& [i, want] : buttons) {
    const auto b = dec.decode(rec.reports[i].bytes, "r3");
    EXPECT_EQ(find(b, usage(9, 1))->value, want.first) << i;
    EXPECT_EQ(find(b, usage(9, 2))->value, want.second) << i;
  }
  // Integrated: Ry = -30/350 of full rate for 1 s turns the tool about -y.
  ToolMapping m;
  HidToolMapper mapper(DeviceRole::SixDof, m);
  mapper.advance(0.0);
  mapper.apply(r);
  const auto s = mapper.advance(1.0);
  const double angleDeg = glm::degrees(glm::angle(s.orientation));
  EXPECT_NEAR(angleDeg, 30.0 / 350.0 * m.sixDof.maxRateDegPerS, 1e-9);
  EXPECT_NEAR(glm::axis(s.orientation).y, -1.0, 1e-12);
}

TEST(OpenDevice, SpecsOpenTheRightSourceOrNameTheProblem) {
  ABLATE_REQUIRE_SHARED("data/hid/wacom_pen_tablet_056a_0081");
  const std::string file = hid("wacom_pen_tablet_056a_0081/recording.hid").string();
  auto dev = openDevice("hidrec:" + file);
  std::size_t reports = 0;
  for (double t = 0.0; t < 40.0; t += 0.5) {
    reports += dev->poll(t).reports.size();  // the capture lasts 35.7 s
  }
  EXPECT_EQ(reports, 1273U);
  EXPECT_EQ(dev->poll(40.0).status, DeviceStatus::Ended);
  // Each error starts with what it could not open and says why.
  const std::pair<const char*, const char*> bad[] = {
      {"tablet", "tablet: unknown device (expected hid, hid:PATH, replay:FILE or hidrec:FILE)"},
      {"replay:", "replay:: unknown device"},
      {"hid:/dev/no-such-hidraw",
       hidBackendAvailable() ? "/dev/no-such-hidraw: cannot open to read its report descriptor"
                             : "/dev/no-such-hidraw: this build has no hidapi backend"},
      {"replay:/no/such/file.jsonl",
       "/no/such/file.jsonl: file not found; expected a regular file (tool recording)"}};
  for (const auto& [spec, message] : bad) {
    try {
      (void)openDevice(spec);
      ADD_FAILURE() << spec << " opened";
    } catch (const ablate::InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(message, 0), 0U) << spec << ": " << e.what();
    }
  }
}
