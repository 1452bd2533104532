#pragma once
// USB hot-plug (built when libusb is found: ABLATE_HAVE_LIBUSB). libusb's hot-plug callbacks
// where the platform has them, otherwise a comparison of device lists at each poll. The live
// HID device notices an unplug by itself (its read fails); this tells the app when a device
// (re)appears so it can reopen it.
#include <cstdint>
#include <memory>
#include <vector>

namespace ablate::devices {

struct UsbEvent {
  bool arrived = false;  // false: left
  std::uint16_t vendorId = 0, productId = 0;
  std::uint8_t bus = 0, address = 0;
};

class UsbHotplugMonitor {
 public:
  // vendorId/productId 0 match any. Throws InputError when libusb cannot start.
  explicit UsbHotplugMonitor(std::uint16_t vendorId = 0, std::uint16_t productId = 0);
  ~UsbHotplugMonitor();
  UsbHotplugMonitor(const UsbHotplugMonitor&) = delete;
  UsbHotplugMonitor& operator=(const UsbHotplugMonitor&) = delete;
  // Events since the previous call (never blocks); the first call reports present devices.
  std::vector<UsbEvent> poll();
  [[nodiscard]] bool usesCallbacks() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace ablate::devices
