#pragma once
// HID 1.11 report descriptors (§6.2.2): parsed into a flat field map, and input reports
// decoded into usage values. Malformed input throws InputError naming `where` and the byte
// offset; nothing here reads out of bounds (the parser and decoder have a libFuzzer target).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ablate::devices {

// Extended usage: page in the high 16 bits, usage ID in the low 16.
constexpr std::uint32_t usage(std::uint16_t page, std::uint16_t id) {
  return (std::uint32_t{page} << 16) | id;
}
constexpr std::uint16_t usagePage(std::uint32_t u) { return static_cast<std::uint16_t>(u >> 16); }

enum class ReportKind : std::uint8_t { Input, Output, Feature };

struct HidCollection {
  std::uint32_t usage = 0;
  std::uint8_t type = 0;  // 0 physical, 1 application, 2 logical, ...
  int parent = -1;        // index into ReportDescriptor::collections, -1 at top level
};

// One main item (Input/Output/Feature): `count` elements of `bitSize` bits each.
struct HidField {
  ReportKind kind = ReportKind::Input;
  std::uint8_t reportId = 0;            // 0 when the descriptor uses no report IDs
  std::uint32_t bitOffset = 0;          // from the first payload bit (after the report ID byte)
  std::uint32_t bitSize = 0;
  std::uint32_t count = 0;
  std::uint32_t flags = 0;              // main item data: bit 0 constant, 1 variable, 2 relative
  std::int32_t logicalMin = 0, logicalMax = 0;
  std::int32_t physicalMin = 0, physicalMax = 0;  // equal to logical when the descriptor gives none
  std::int32_t unitExponent = 0;
  std::uint32_t unit = 0;
  // Variable: one usage per element (the last repeats). Array: index -> usage table.
  std::vector<std::uint32_t> usages;
  std::uint32_t application = 0;        // usage of the enclosing application collection
  int collection = -1;                  // innermost enclosing collection

  [[nodiscard]] bool isConstant() const { return (flags & 1U) != 0; }
  [[nodiscard]] bool isVariable() const { return (flags & 2U) != 0; }
  [[nodiscard]] bool isRelative() const { return (flags & 4U) != 0; }
  [[nodiscard]] bool isSigned() const { return logicalMin < 0; }
};

struct ReportDescriptor {
  std::vector<HidField> fields;
  std::vector<HidCollection> collections;
  bool usesReportIds = false;
  // Usages of the top-level application collections, in order.
  [[nodiscard]] std::vector<std::uint32_t> applications() const;
  // Declared payload size in bytes (without the ID byte) of a report; 0 when undeclared.
  [[nodiscard]] std::size_t reportBytes(ReportKind kind, std::uint8_t reportId) const;
};

// Throws InputError(where, "byte N: ...") for truncated or long items, unbalanced collections
// or push/pop, absurd sizes or counts, reserved item types.
[[nodiscard]] ReportDescriptor parseReportDescriptor(std::span<const std::uint8_t> bytes,
                                                     const std::string& where);

struct UsageValue {
  std::uint32_t usage = 0;
  std::int32_t value = 0;      // logical value (1 for an active array usage)
  double physical = 0.0;       // scaled to the physical range, times 10^unitExponent
  std::int32_t logicalMin = 0, logicalMax = 0;
  std::uint32_t unit = 0;
  std::uint32_t application = 0;
  std::uint8_t reportId = 0;
  bool relative = false;
  friend bool operator==(const UsageValue&, const UsageValue&) = default;
};

// Decodes one input report (report ID first when the descriptor uses IDs). Reports longer than
// declared are accepted (a real quirk); shorter ones and unknown IDs throw InputError.
// Elements wider than 32 bits are not decoded.
[[nodiscard]] std::vector<UsageValue> decodeInputReport(const ReportDescriptor& desc,
                                                        std::span<const std::uint8_t> report,
                                                        const std::string& where);

// Human-readable usage name ("Generic Desktop/X", "Digitizer/Tip Pressure", "0xff00/0x0001").
[[nodiscard]] std::string usageName(std::uint32_t usage);

}  // namespace ablate::devices
