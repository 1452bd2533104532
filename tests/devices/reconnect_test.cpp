// Unplug and replug: the live device is reopened when it comes back, energy stays off while it
// is gone and needs a fresh press afterwards (the same path the hidapi device takes).
#include <gtest/gtest.h>

#include <memory>

#include "ablate/devices/reconnect.hpp"
#include "ablate/devices/safety.hpp"
#include "ablate/devices/scripted.hpp"
#include "ablate/error.hpp"

using namespace ablate::devices;

TEST(Reconnect, UnpluggedDeviceIsReopenedAndNeedsAFreshPress) {
  bool present = true;
  int opened = 0;
  MockDevice* current = nullptr;
  auto open = [&]() -> std::unique_ptr<ToolDevice> {
    if (!present) {
      throw ablate::InputError("hid /dev/hidraw9", "no such device");
    }
    auto m = std::make_unique<MockDevice>("pen");
    m->next.state.energyOn = true;  // the switch is held throughout
    m->next.state.powerW = 30.0;
    current = m.get();
    ++opened;
    return m;
  };
  std::vector<std::string> log;
  auto first = open();
  auto reconnecting = std::make_unique<ReconnectingDevice>(
      open, std::move(first), "pen", 0.5, [&](const std::string& m) { log.push_back(m); });
  ReconnectingDevice* rd = reconnecting.get();
  SafetyInterlock dev(std::move(reconnecting), SafetyConfig{0.2});
  double t = 0.0;
  auto tick = [&] {
    if (current != nullptr) {
      current->next.lastInputS = t;
    }
    const DeviceSample s = dev.poll(t);
    t += 0.05;
    return s;
  };
  EXPECT_TRUE(tick().state.energyOn);
  // Unplug: the open device reports Disconnected, and reopening fails while it is away.
  current->next.status = DeviceStatus::Disconnected;
  current = nullptr;
  present = false;
  for (int i = 0; i < 20; ++i) {
    const DeviceSample s = tick();
    EXPECT_EQ(s.status, DeviceStatus::Disconnected);
    EXPECT_FALSE(s.state.energyOn);
  }
  EXPECT_EQ(opened, 1);
  // Replug with the switch still held: reopened within one retry period, energy stays off.
  present = true;
  bool back = false;
  for (int i = 0; i < 12 && !back; ++i) {
    const DeviceSample s = tick();
    back = s.status == DeviceStatus::Ok;
    EXPECT_FALSE(s.state.energyOn);
  }
  EXPECT_TRUE(back);
  EXPECT_EQ(opened, 2);
  EXPECT_EQ(rd->reconnects(), 1);
  ASSERT_FALSE(log.empty());
  EXPECT_NE(log.back().find("is back"), std::string::npos);
  EXPECT_FALSE(tick().state.energyOn);   // still held since before the dropout
  current->next.state.energyOn = false;  // release ...
  EXPECT_FALSE(tick().state.energyOn);
  current->next.state.energyOn = true;  // ... and press again
  EXPECT_TRUE(tick().state.energyOn);
}
