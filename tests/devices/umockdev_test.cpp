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
#include "shared_data.hpp"

using namespace ablate::devices;

namespace {

constexpr const char* kTestbed = R"(P: /devices/pci0000:00/usb1/1-1
N: bus/usb/001/002
E: SUBSYSTEM=usb
E: DEVTYPE=usb_device
E: DEVNAME=/dev/bus/usb/001/002
E: BUSNUM=001
E: DEVNUM=002
A: idVendor=056a
A: idProduct=0081
A: manufacturer=WACOM
A: product=WACOM Pen Tablet
A: busnum=1
A: devnum=2
A: speed=12
A: bConfigurationValue=1
H: descriptors=12010002000000406A058100000101020001090212000101008032090400000003000000

P: /devices/pci0000:00/usb1/1-1/1-1:1.0
E: SUBSYSTEM=usb
E: DEVTYPE=usb_interface
A: bInterfaceNumber=00

P: /devices/pci0000:00/usb1/1-1/1-1:1.0/0003:056A:0081.0001
E: SUBSYSTEM=hid
E: HID_ID=0003:0000056A:00000081
E: HID_NAME=WACOM Pen Tablet
E: HID_UNIQ=

P: /devices/pci0000:00/usb1/1-1/1-1:1.0/0003:056A:0081.0001/hidraw/hidraw0
N: hidraw0
E: SUBSYSTEM=hidraw
E: DEVNAME=/dev/hidraw0
A: dev=247:0

)";

// Plays the device's side of /dev/hidraw0: descriptor ioctls, and reads served from a queue.
struct FakeHidraw {
  std::vector<std::uint8_t> descriptor;
  std::mutex mutex;
  std::deque<std::vector<std::uint8_t>> queue;
  UMockdevIoctlClient* pendingRead = nullptr;  // a blocked hid_read() waiting for data
  bool unplugged = false;

  static void serve(UMockdevIoctlClient* client, const std::vector<std::uint8_t>& bytes) {
    UMockdevIoctlData* buf = umockdev_ioctl_client_get_arg(client);
    const auto n = std::min<std::size_t>(bytes.size(), static_cast<std::size_t>(buf->data_len));
    std::memcpy(buf->data, bytes.data(), n);
    umockdev_ioctl_client_complete(client, static_cast<glong>(n), 0);
  }
  void push(std::vector<std::uint8_t> bytes) {
    std::lock_guard lock(mutex);
    if (pendingRead != nullptr) {
      serve(pendingRead, bytes);
      g_object_unref(pendingRead);
      pendingRead = nullptr;
    } else {
      queue.push_back(std::move(bytes));
    }
  }
  void unplug() {
    std::lock_guard lock(mutex);
    unplugged = true;
    if (pendingRead != nullptr) {
      umockdev_ioctl_client_complete(pendingRead, -1, ENODEV);
      g_object_unref(pendingRead);
      pendingRead = nullptr;
    }
  }
  bool drained() {
    std::lock_guard lock(mutex);
    return queue.empty() && pendingRead != nullptr;
  }

  static gboolean onIoctl(UMockdevIoctlBase* /*handler*/, UMockdevIoctlClient* client, gpointer self) {
    auto* f = static_cast<FakeHidraw*>(self);
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    GError* error = nullptr;
    if (request == HIDIOCGRDESCSIZE) {
      UMockdevIoctlData* out = umockdev_ioctl_data_resolve(arg, 0, sizeof(int), &error);
      if (out == nullptr) {
        return FALSE;
      }
      const int size = static_cast<int>(f->descriptor.size());
      std::memcpy(out->data, &size, sizeof size);
      umockdev_ioctl_client_complete(client, 0, 0);
      g_object_unref(out);
      return TRUE;
    }
    if (request == HIDIOCGRDESC) {
      UMockdevIoctlData* out = umockdev_ioctl_data_resolve(arg, 0, sizeof(hidraw_report_descriptor), &error);
      if (out == nullptr) {
        return FALSE;
      }
      auto* d = reinterpret_cast<hidraw_report_descriptor*>(out->data);
      d->size = static_cast<__u32>(f->descriptor.size());
      std::memcpy(d->value, f->descriptor.data(), f->descriptor.size());
      umockdev_ioctl_client_complete(client, 0, 0);
      g_object_unref(out);
      return TRUE;
    }
    return FALSE;
  }
  static gboolean onRead(UMockdevIoctlBase* /*handler*/, UMockdevIoctlClient* client, gpointer self) {
    auto* f = static_cast<FakeHidraw*>(self);
    std::lock_guard lock(f->mutex);
    if (!f->queue.empty()) {
      serve(client, f->queue.front());
      f->queue.pop_front();
    } else if (f->unplugged) {
      umockdev_ioctl_client_complete(client, -1, ENODEV);
    } else {
      f->pendingRead = static_cast<UMockdevIoctlClient*>(g_object_ref(client));
    }
    return TRUE;
  }
};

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
