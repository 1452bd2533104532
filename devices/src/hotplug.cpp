#include "ablate/devices/hotplug.hpp"

#include <algorithm>
#include <string>

#include <libusb.h>

#include "ablate/error.hpp"

namespace ablate::devices {

struct UsbHotplugMonitor::Impl {
  libusb_context* ctx = nullptr;
  libusb_hotplug_callback_handle handle = 0;
  bool callbacks = false;
  std::uint16_t vid = 0, pid = 0;
  std::vector<UsbEvent> pending;
  std::vector<UsbEvent> present;  // polling fallback: the last device list

  bool matches(std::uint16_t v, std::uint16_t p) const { return (vid == 0 || v == vid) && (pid == 0 || p == pid); }

  static UsbEvent describe(libusb_device* dev, bool arrived) {
    libusb_device_descriptor d{};
    UsbEvent e;
    if (libusb_get_device_descriptor(dev, &d) == 0) {
      e.vendorId = d.idVendor;
      e.productId = d.idProduct;
    }
    e.arrived = arrived;
    e.bus = libusb_get_bus_number(dev);
    e.address = libusb_get_device_address(dev);
    return e;
  }

  static int LIBUSB_CALL onHotplug(libusb_context* /*ctx*/, libusb_device* dev, libusb_hotplug_event event,
                                   void* self) {
    auto* impl = static_cast<Impl*>(self);
    const UsbEvent e = describe(dev, event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED);
    if (impl->matches(e.vendorId, e.productId)) {
      impl->pending.push_back(e);
    }
    return 0;  // stay registered
  }

  void pollList() {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx, &list);
    std::vector<UsbEvent> now;
    for (ssize_t i = 0; i < n; ++i) {
      const UsbEvent e = describe(list[i], true);
      if (matches(e.vendorId, e.productId)) {
        now.push_back(e);
      }
    }
    if (list != nullptr) {
      libusb_free_device_list(list, 1);
    }
    auto same = [](const UsbEvent& a, const UsbEvent& b) { return a.bus == b.bus && a.address == b.address; };
    for (const auto& e : now) {
      if (std::none_of(present.begin(), present.end(),
                       [&](const UsbEvent& p) { return same(p, e); })) {
        pending.push_back(e);
      }
    }
    for (auto e : present) {
      if (std::none_of(now.begin(), now.end(), [&](const UsbEvent& p) { return same(p, e); })) {
        e.arrived = false;
        pending.push_back(e);
      }
    }
    present = std::move(now);
  }
};

UsbHotplugMonitor::UsbHotplugMonitor(std::uint16_t vendorId, std::uint16_t productId) : impl_(std::make_unique<Impl>()) {
  impl_->vid = vendorId;
  impl_->pid = productId;
  const int rc = libusb_init(&impl_->ctx);
  if (rc != 0) {
    throw InputError("libusb", std::string("cannot start: ") + libusb_error_name(rc));
  }
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) != 0) {
    const int r = libusb_hotplug_register_callback(
        impl_->ctx,
        static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
        LIBUSB_HOTPLUG_ENUMERATE, vendorId != 0 ? vendorId : LIBUSB_HOTPLUG_MATCH_ANY,
        productId != 0 ? productId : LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, &Impl::onHotplug,
        impl_.get(), &impl_->handle);
    impl_->callbacks = r == LIBUSB_SUCCESS;
  }
}

UsbHotplugMonitor::~UsbHotplugMonitor() {
  if (impl_->callbacks) {
    libusb_hotplug_deregister_callback(impl_->ctx, impl_->handle);
  }
  libusb_exit(impl_->ctx);
}

std::vector<UsbEvent> UsbHotplugMonitor::poll() {
  if (impl_->callbacks) {
    timeval zero{0, 0};
    libusb_handle_events_timeout_completed(impl_->ctx, &zero, nullptr);
  } else {
    impl_->pollList();
  }
  std::vector<UsbEvent> out;
  out.swap(impl_->pending);
  return out;
}

bool UsbHotplugMonitor::usesCallbacks() const { return impl_->callbacks; }

}  // namespace ablate::devices
