// The real hidapi path without hardware: umockdev fakes sysfs/udev so hidapi enumerates a
// hidraw device, and an ioctl handler answers the descriptor ioctls and feeds the Wacom
// tablet's recorded reports to hidapi's blocking reads. Runs under umockdev-wrapper (ctest).
#include <gtest/gtest.h>

#include <linux/hidraw.h>
#include <sys/ioctl.h>
#include <umockdev.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "ablate/devices/hid_files.hpp"
#include "ablate/devices/hid_live.hpp"
#ifdef ABLATE_HAVE_LIBUSB
#include "ablate/devices/hotplug.hpp"
#endif
#include "ablate/devices/safety.hpp"
#include "fake_hidraw.hpp"
#include "shared_data.hpp"

using namespace ablate::devices;
using ablate::testing::FakeHidraw;
using ablate::testing::kTestbed;

namespace {

template <class Pred>
bool waitFor(Pred pred, double seconds = 10.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return pred();
}

}  // namespace

TEST(HidapiUnderUmockdev, EnumeratesOpensReadsAndDropsEnergyOnUnplug) {
  ABLATE_REQUIRE_SHARED("data/hid/wacom_pen_tablet_056a_0081");
  const auto rec = readHidRecorder(ablate::testing::sharedPath("data/hid/wacom_pen_tablet_056a_0081/recording.hid"));

  UMockdevTestbed* testbed = umockdev_testbed_new();
  ASSERT_TRUE(umockdev_in_mock_environment()) << "run this test under umockdev-wrapper (ctest does)";
  GError* error = nullptr;
  ASSERT_TRUE(umockdev_testbed_add_from_string(testbed, kTestbed, &error)) << (error ? error->message : "");
  FakeHidraw fake;
  fake.descriptor = rec.descriptor;
  UMockdevIoctlBase* handler = umockdev_ioctl_base_new();
  g_signal_connect(handler, "handle-ioctl", G_CALLBACK(&FakeHidraw::onIoctl), &fake);
  g_signal_connect(handler, "handle-read", G_CALLBACK(&FakeHidraw::onRead), &fake);
  ASSERT_TRUE(umockdev_testbed_attach_ioctl(testbed, "/dev/hidraw0", handler, &error)) << (error ? error->message : "");

  // Enumeration through hidapi sees the fake device with its VID:PID and product string.
  const auto all = enumerateHid();
  ASSERT_EQ(all.size(), 1U);
  EXPECT_EQ(all[0].path, "/dev/hidraw0");
  EXPECT_EQ(all[0].identity.vendorId, 0x056a);
  EXPECT_EQ(all[0].identity.productId, 0x0081);
  EXPECT_EQ(readHidDescriptor("/dev/hidraw0"), rec.descriptor);  // via HIDIOCGRDESC

  HidOpenOptions options;
  options.readTimeoutMs = -1;  // blocking reads: the preload does not wrap poll()
  options.mapping.pen.energy = PenEnergySwitch::TipSwitch;
  auto hid = openHidDevice("/dev/hidraw0", options);
  ASSERT_EQ(hid->decoder().role(), DeviceRole::Pen);
  auto* raw = hid.get();
  SafetyInterlock dev(std::move(hid), SafetyConfig{30.0});

  // Every recorded report arrives through hid_read() byte for byte.
  const auto t0 = std::chrono::steady_clock::now();
  auto now = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  std::vector<RawReport> got;
  for (const auto& r : rec.reports) {
    fake.push(r.bytes);
  }
  ASSERT_TRUE(waitFor([&] {
    for (auto& r : dev.poll(now()).reports) {
      got.push_back(std::move(r));
    }
    return got.size() >= rec.reports.size();
  }));
  ASSERT_EQ(got.size(), rec.reports.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].bytes, rec.reports[i].bytes) << i;
  }
  EXPECT_EQ(raw->badReports(), 0U);

  // Pen down (tip switch) -> energy on; then the device is unplugged mid-stream.
  std::vector<std::uint8_t> tipDown;
  for (const auto& r : rec.reports) {
    if ((r.bytes[1] & 0x01) != 0 && ((r.bytes[1] >> 5) & 3) == 0) {
      tipDown = r.bytes;
    }
  }
  ASSERT_FALSE(tipDown.empty());
  fake.push(tipDown);
  ASSERT_TRUE(waitFor([&] { return dev.poll(now()).state.energyOn; }));
  ASSERT_TRUE(waitFor([&] { return fake.drained(); }));  // the reader is blocked in hid_read again
  fake.unplug();
  // Poll (with a deadline, not a fixed sleep) until the reader thread has seen the error: the
  // tick that reports Disconnected is the one that turns energy off, and every tick before it
  // still saw a live device holding its switch.
  DeviceSample after;
  int liveTicks = 0;
  ASSERT_TRUE(waitFor([&] {
    after = dev.poll(now());
    if (after.status != DeviceStatus::Disconnected) {
      ++liveTicks;
      EXPECT_TRUE(after.state.energyOn) << "tick " << liveTicks << " before the disconnect was seen";
    }
    return after.status == DeviceStatus::Disconnected;
  }));
  EXPECT_FALSE(after.state.energyOn);
  ASSERT_FALSE(dev.events().empty());
  EXPECT_NE(dev.events().back().message.find("energy off"), std::string::npos) << dev.events().back().message;

  dev.poll(now());
  g_object_unref(handler);
  g_object_unref(testbed);
}

#ifdef ABLATE_HAVE_LIBUSB
TEST(LibusbUnderUmockdev, HotplugSeesTheDeviceArriveAndLeave) {
  UMockdevTestbed* testbed = umockdev_testbed_new();
  ASSERT_TRUE(umockdev_in_mock_environment()) << "run this test under umockdev-wrapper (ctest does)";
  GError* error = nullptr;
  ASSERT_TRUE(umockdev_testbed_add_from_string(testbed, kTestbed, &error)) << (error ? error->message : "");
  UsbHotplugMonitor monitor(0x056a, 0x0081);
  std::vector<UsbEvent> events;
  ASSERT_TRUE(waitFor(
      [&] {
        for (const auto& e : monitor.poll()) {
          events.push_back(e);
        }
        return !events.empty();
      },
      5.0));
  EXPECT_TRUE(events[0].arrived);
  EXPECT_EQ(events[0].vendorId, 0x056a);
  EXPECT_EQ(events[0].productId, 0x0081);
  // Unplug: the kernel's "remove" uevent (umockdev sends it) reaches libusb's hot-plug path.
  umockdev_testbed_uevent(testbed, "/sys/devices/pci0000:00/usb1/1-1", "remove");
  umockdev_testbed_remove_device(testbed, "/sys/devices/pci0000:00/usb1/1-1");
  events.clear();
  EXPECT_TRUE(waitFor(
      [&] {
        for (const auto& e : monitor.poll()) {
          events.push_back(e);
        }
        return !events.empty();
      },
      5.0))
      << (monitor.usesCallbacks() ? "hot-plug callbacks" : "polling");
  if (!events.empty()) {
    EXPECT_FALSE(events[0].arrived);
  }
  g_object_unref(testbed);
}
#endif
