#pragma once
// Files for bringing up a device: report descriptors (raw bytes or hex text) and hid-recorder
// captures (`R:` descriptor, `N:` name, `I:` bus vid pid, `E: <s> <len> <bytes>` reports).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ablate/devices/device.hpp"

namespace ablate::devices {

struct DeviceIdentity {
  std::uint16_t vendorId = 0;
  std::uint16_t productId = 0;
  std::string product;  // product string, may be empty
  friend bool operator==(const DeviceIdentity&, const DeviceIdentity&) = default;
};

// Hex text ("05 01 09 02 ...", optionally prefixed "R: <len>") or raw bytes: a file whose bytes
// are all hex digits and whitespace is read as text. Throws InputError naming the file.
[[nodiscard]] std::vector<std::uint8_t> readDescriptorFile(const std::filesystem::path& file);
// Space-separated hex bytes; throws InputError(where, ...) on a bad token.
[[nodiscard]] std::vector<std::uint8_t> parseHexBytes(const std::string& text, const std::string& where);

struct HidRecording {
  std::vector<std::uint8_t> descriptor;        // from `R:`, empty if absent
  std::optional<DeviceIdentity> identity;      // from `I:` (+ `N:`)
  std::vector<RawReport> reports;              // `E:` lines, in file order
};
// Comment lines (#) and unknown line types are skipped; a malformed `E:` line (length not
// matching its bytes, bad hex) throws InputError naming file:line.
[[nodiscard]] HidRecording readHidRecorder(const std::filesystem::path& file);
[[nodiscard]] HidRecording parseHidRecorder(const std::string& text, const std::string& where);

}  // namespace ablate::devices
