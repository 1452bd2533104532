// The descriptor parser and report decoder against hand-assembled descriptors whose field
// layout follows from the HID 1.11 rules, and malformed ones that must be rejected.
#include <gtest/gtest.h>

#include <cstdint>
#include <iterator>
#include <vector>

#include "ablate/devices/hid_descriptor.hpp"
#include "ablate/error.hpp"

using namespace ablate::devices;
using Bytes = std::vector<std::uint8_t>;

namespace {

// Report 1: 3 buttons (variables), 5 bits padding, X/Y signed 8-bit relative.
// Report 2: a signed 12-bit absolute axis with physical range and unit exponent, then a
// 2-element 8-bit keyboard array. Push/pop brackets a change of usage page.
constexpr std::uint8_t kDescBytes[] = {
    0x05, 0x01, 0x09, 0x02, 0xA1, 0x01,              // GD Mouse, application
    0x85, 0x01,                                      //  report ID 1
    0x05, 0x09, 0x19, 0x01, 0x29, 0x03,              //  buttons 1..3
    0x15, 0x00, 0x25, 0x01, 0x75, 0x01, 0x95, 0x03, 0x81, 0x02,
    0x75, 0x05, 0x95, 0x01, 0x81, 0x03,              //  padding
    0x05, 0x01, 0x09, 0x30, 0x09, 0x31,              //  X, Y
    0x15, 0x81, 0x25, 0x7F, 0x75, 0x08, 0x95, 0x02, 0x81, 0x06,
    0xC0,
    0x05, 0x01, 0x09, 0x08, 0xA1, 0x01,              // GD Multi-axis, application
    0x85, 0x02,
    0xA4,                                            //  push
    0x09, 0x32,                                      //  Z
    0x16, 0x00, 0xF8, 0x26, 0xFF, 0x07,              //  logical -2048..2047
    0x35, 0x00, 0x46, 0xE8, 0x03,                    //  physical 0..1000
    0x55, 0x0E,                                      //  unit exponent -2
    0x75, 0x0C, 0x95, 0x01, 0x81, 0x02,
    0xB4,                                            //  pop: logical 0..1, no physical
    0x75, 0x04, 0x95, 0x01, 0x81, 0x03,              //  pad to a byte
    0x05, 0x07, 0x19, 0x00, 0x29, 0xFF,              //  keyboard array 0..255 ("25 ff" = 255)
    0x15, 0x00, 0x25, 0xFF, 0x75, 0x08, 0x95, 0x02, 0x81, 0x00,
    0xC0,
};

Bytes descBytes() { return {std::begin(kDescBytes), std::end(kDescBytes)}; }

std::string reason(const Bytes& d) {
  try {
    (void)parseReportDescriptor(d, "test");
  } catch (const ablate::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(HidDescriptor, FieldLayoutFollowsTheItems) {
  const auto d = parseReportDescriptor(descBytes(), "test");
  EXPECT_TRUE(d.usesReportIds);
  ASSERT_EQ(d.applications(), (std::vector<std::uint32_t>{usage(1, 2), usage(1, 8)}));
  EXPECT_EQ(d.reportBytes(ReportKind::Input, 1), 3U);
  EXPECT_EQ(d.reportBytes(ReportKind::Input, 2), 4U);
  ASSERT_EQ(d.fields.size(), 6U);
  EXPECT_EQ(d.fields[2].bitOffset, 8U);
  EXPECT_EQ(d.fields[2].logicalMin, -127);
  EXPECT_TRUE(d.fields[2].isRelative());
  EXPECT_EQ(d.fields[3].logicalMin, -2048);
  EXPECT_EQ(d.fields[3].physicalMax, 1000);
  EXPECT_EQ(d.fields[3].unitExponent, -2);
  EXPECT_EQ(d.fields[5].logicalMax, 255);  // the "25 ff" quirk
  EXPECT_EQ(d.fields[5].usages.size(), 256U);
  EXPECT_EQ(d.fields[5].bitOffset, 16U);
}

TEST(HidDescriptor, DecodesVariablesSignsPhysicalAndArrays) {
  const auto d = parseReportDescriptor(descBytes(), "test");
  // buttons 1 and 3, X = -2, Y = +5
  const auto a = decodeInputReport(d, Bytes{0x01, 0x05, 0xFE, 0x05}, "r");
  ASSERT_EQ(a.size(), 5U);
  EXPECT_EQ(a[0].usage, usage(9, 1));
  EXPECT_EQ(a[0].value, 1);
  EXPECT_EQ(a[1].value, 0);
  EXPECT_EQ(a[2].value, 1);
  EXPECT_EQ(a[3].usage, usage(1, 0x30));
  EXPECT_EQ(a[3].value, -2);
  EXPECT_EQ(a[4].value, 5);
  // Z = -2048 (0x800 in 12 bits) -> physical 0 * 10^-2; keys 0x05 and none.
  const auto b = decodeInputReport(d, Bytes{0x02, 0x00, 0x08, 0x05, 0x00}, "r");
  ASSERT_EQ(b.size(), 2U);
  EXPECT_EQ(b[0].usage, usage(1, 0x32));
  EXPECT_EQ(b[0].value, -2048);
  EXPECT_DOUBLE_EQ(b[0].physical, 0.0);
  EXPECT_EQ(b[1].usage, usage(7, 0x05));
  // Z = +2047 -> physical 1000 * 10^-2 = 10
  const auto c = decodeInputReport(d, Bytes{0x02, 0xFF, 0x07, 0x00, 0x00}, "r");
  EXPECT_EQ(c[0].value, 2047);
  EXPECT_NEAR(c[0].physical, 10.0, 1e-12);
  EXPECT_EQ(c.size(), 1U);  // no key held
}

TEST(HidDescriptor, LongerReportsAreAcceptedShorterAndUnknownRejected) {
  const auto d = parseReportDescriptor(descBytes(), "test");
  EXPECT_EQ(decodeInputReport(d, Bytes{0x01, 0x00, 0x00, 0x00, 0xAA, 0xBB}, "r").size(), 5U);
  EXPECT_THROW((void)decodeInputReport(d, Bytes{0x01, 0x00}, "r"), ablate::InputError);
  EXPECT_THROW((void)decodeInputReport(d, Bytes{0x07, 0x00, 0x00, 0x00}, "r"), ablate::InputError);
  EXPECT_THROW((void)decodeInputReport(d, Bytes{}, "r"), ablate::InputError);
}

TEST(HidDescriptor, MalformedDescriptorsAreErrorsNamingTheByte) {
  Bytes truncated = descBytes();
  truncated.resize(32);        // an item boundary (after "05 01")
  truncated.push_back(0x26);   // logical maximum announcing 2 data bytes, none follow
  EXPECT_NE(reason(truncated).find("truncated item"), std::string::npos) << reason(truncated);
  Bytes unbalanced = descBytes();
  unbalanced.pop_back();
  EXPECT_NE(reason(unbalanced).find("left open"), std::string::npos);
  EXPECT_NE(reason(Bytes{0xC0}).find("end collection without"), std::string::npos);
  EXPECT_NE(reason(Bytes{0x76, 0x01, 0x01}).find("report size 257"), std::string::npos);
  EXPECT_NE(reason(Bytes{0x96, 0xFF, 0xFF}).find("report count 65535"), std::string::npos);
  EXPECT_NE(reason(Bytes{0xFE, 0x02, 0x10, 0x00, 0x00}).find("long items"), std::string::npos);
  EXPECT_NE(reason(Bytes{0xFE, 0x08, 0x10}).find("truncated long item"), std::string::npos);
  EXPECT_NE(reason(Bytes{0xB4}).find("pop without push"), std::string::npos);
  EXPECT_NE(reason(Bytes{0x85, 0x00}).find("report ID 0"), std::string::npos);
  EXPECT_NE(reason(Bytes{0x19, 0x05, 0x29, 0x01}).find("below usage minimum"), std::string::npos);
  // 32 bits x 4096 = 16 KiB exceeds the per-report bound
  EXPECT_NE(reason(Bytes{0x75, 0x20, 0x96, 0x00, 0x10, 0x81, 0x02}).find("exceeds"), std::string::npos);
  EXPECT_NE(reason(Bytes{0x0C}).find("reserved item type"), std::string::npos);
  EXPECT_NE(reason(Bytes{}).find("no reports"), std::string::npos);
  EXPECT_EQ(reason(truncated).rfind("test: byte ", 0), 0U);
}

TEST(HidDescriptor, UsageNames) {
  EXPECT_EQ(usageName(usage(1, 0x30)), "Generic Desktop/X");
  EXPECT_EQ(usageName(usage(0x0D, 0x42)), "Digitizer/Tip Switch");
  EXPECT_EQ(usageName(usage(9, 3)), "Button/3");
  EXPECT_EQ(usageName(usage(0xFF00, 1)), "0xff00/0x0001");
}
