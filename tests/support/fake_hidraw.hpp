#pragma once
// A hidraw device played by the test under umockdev: the sysfs/udev testbed of a Wacom pen
// tablet at /dev/hidraw0, and an ioctl handler that answers the descriptor ioctls and serves
// reads from a queue the test fills. Processes started by the test (the `ablate` binary) see
// the same device: the handler serves them through umockdev's socket.
#include <linux/hidraw.h>
#include <sys/ioctl.h>
#include <umockdev.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <deque>
#include <mutex>
#include <vector>

namespace ablate::testing {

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

}  // namespace ablate::testing
