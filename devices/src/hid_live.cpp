#include "ablate/devices/hid_live.hpp"

#include <fcntl.h>
#include <linux/hidraw.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cwchar>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>

#include <hidapi/hidapi.h>

#include "ablate/error.hpp"

namespace ablate::devices {
namespace {

std::string narrow(const wchar_t* w) {
  std::string out;
  if (w == nullptr) {
    return out;
  }
  for (; *w != 0; ++w) {
    out += (*w < 128 ? static_cast<char>(*w) : '?');
  }
  return out;
}

void initHidapi() {
  static const int rc = hid_init();  // once per process; hid_exit is left to process exit
  if (rc != 0) {
    throw InputError("hidapi", "hid_init failed");
  }
}

// Reads on its own thread and stamps reports with the steady clock, in seconds since open.
// The thread shares its state by shared_ptr so a blocking reader can outlive the source.
class HidapiSource final : public ReportSource {
 public:
  HidapiSource(hid_device* dev, int readTimeoutMs) : shared_(std::make_shared<Shared>()) {
    shared_->dev = dev;
    shared_->timeoutMs = readTimeoutMs;
    shared_->start = std::chrono::steady_clock::now();
    reader_ = std::thread([s = shared_] { run(*s); });
  }
  ~HidapiSource() override {
    shared_->stop = true;
    // A blocking read returns only with data or an error; with a timeout the loop sees `stop`.
    if (shared_->timeoutMs >= 0 || shared_->disconnected) {
      reader_.join();
      hid_close(shared_->dev);
    } else {
      reader_.detach();  // the handle stays open with the blocked thread rather than closed under it
    }
  }
  HidapiSource(const HidapiSource&) = delete;
  HidapiSource& operator=(const HidapiSource&) = delete;

  std::vector<RawReport> take(double timeS) override {
    std::lock_guard lock(shared_->mutex);
    // Live time: the simulation's clock is mapped onto the reader's at the first poll.
    if (!mapped_) {
      offsetS_ = timeS - shared_->secondsSinceStart();
      mapped_ = true;
    }
    std::vector<RawReport> out(std::make_move_iterator(shared_->queue.begin()),
                               std::make_move_iterator(shared_->queue.end()));
    shared_->queue.clear();
    for (auto& r : out) {
      r.timeS += offsetS_;
    }
    return out;
  }
  [[nodiscard]] DeviceStatus status() const override {
    return shared_->disconnected ? DeviceStatus::Disconnected : DeviceStatus::Ok;
  }
  [[nodiscard]] bool live() const override { return true; }

 private:
  struct Shared {
    hid_device* dev = nullptr;
    int timeoutMs = 0;
    std::chrono::steady_clock::time_point start;
    std::atomic<bool> stop{false};
    std::atomic<bool> disconnected{false};
    std::mutex mutex;
    std::deque<RawReport> queue;
    [[nodiscard]] double secondsSinceStart() const {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
  };
  static void run(Shared& s) {
    std::vector<unsigned char> buf(4096);
    while (!s.stop) {
      const int n = s.timeoutMs < 0 ? hid_read(s.dev, buf.data(), buf.size())
                                    : hid_read_timeout(s.dev, buf.data(), buf.size(), s.timeoutMs);
      if (n < 0) {
        s.disconnected = true;
        return;
      }
      if (n == 0) {
        continue;
      }
      RawReport r;
      r.timeS = s.secondsSinceStart();
      r.bytes.assign(buf.begin(), buf.begin() + n);
      std::lock_guard lock(s.mutex);
      s.queue.push_back(std::move(r));
    }
  }

  std::shared_ptr<Shared> shared_;
  std::thread reader_;
  bool mapped_ = false;
  double offsetS_ = 0.0;
};

}  // namespace

bool hidBackendAvailable() { return true; }

std::vector<HidDeviceInfo> enumerateHid() {
  initHidapi();
  std::vector<HidDeviceInfo> out;
  hid_device_info* all = hid_enumerate(0, 0);
  for (const hid_device_info* d = all; d != nullptr; d = d->next) {
    HidDeviceInfo i;
    i.path = d->path != nullptr ? d->path : "";
    i.identity = {d->vendor_id, d->product_id, narrow(d->product_string)};
    i.manufacturer = narrow(d->manufacturer_string);
    i.interfaceNumber = d->interface_number;
    i.usagePage = d->usage_page;
    i.usage = d->usage;
    out.push_back(std::move(i));
  }
  hid_free_enumeration(all);
  return out;
}

std::vector<std::uint8_t> readHidDescriptor(const std::string& path) {
  // sysfs first (no device permissions needed), then the ioctl on the node itself.
  const auto node = std::filesystem::path(path).filename();
  std::ifstream sys(std::filesystem::path("/sys/class/hidraw") / node / "device/report_descriptor", std::ios::binary);
  if (sys) {
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(sys)), std::istreambuf_iterator<char>());
    if (!bytes.empty()) {
      return bytes;
    }
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) {
    throw InputError(path, "cannot open to read its report descriptor");
  }
  int size = 0;
  hidraw_report_descriptor desc{};
  const bool ok = ::ioctl(fd, HIDIOCGRDESCSIZE, &size) == 0 && size > 0 && size <= HID_MAX_DESCRIPTOR_SIZE &&
                  ((desc.size = static_cast<__u32>(size)), ::ioctl(fd, HIDIOCGRDESC, &desc) == 0);
  ::close(fd);
  if (!ok) {
    throw InputError(path, "cannot read the report descriptor (HIDIOCGRDESC)");
  }
  return {desc.value, desc.value + size};
}

std::unique_ptr<HidToolDevice> openHidDevice(const std::string& path, const HidOpenOptions& options) {
  initHidapi();
  std::optional<DeviceIdentity> id;
  for (const auto& d : enumerateHid()) {
    if (d.path == path) {
      id = d.identity;
    }
  }
  auto desc = parseReportDescriptor(readHidDescriptor(path), path + ": report descriptor");
  hid_device* dev = hid_open_path(path.c_str());
  if (dev == nullptr) {
    throw InputError(path, "cannot open HID device (permissions? udev rule?)");
  }
  char vidpid[16];
  std::snprintf(vidpid, sizeof vidpid, "%04x:%04x", id ? id->vendorId : 0, id ? id->productId : 0);
  std::string name = std::string("hid ") + vidpid + (id && !id->product.empty() ? " " + id->product : "");
  return std::make_unique<HidToolDevice>(HidDecoder(std::move(desc), id), options.mapping,
                                         std::make_unique<HidapiSource>(dev, options.readTimeoutMs), name);
}

}  // namespace ablate::devices
