#include "ablate/devices/hid_descriptor.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include "ablate/error.hpp"

namespace ablate::devices {
namespace {

// Bounds that no real device comes near; they keep hostile descriptors from exhausting memory.
constexpr std::uint32_t kMaxReportSizeBits = 256;  // Linux's limit too; values decode up to 32
constexpr std::uint32_t kMaxReportCount = 4096;
constexpr std::uint32_t kMaxReportBits = 8 * 4096;  // per report
constexpr std::size_t kMaxUsagesPerItem = 65536;
constexpr std::size_t kMaxStackDepth = 32;
constexpr std::size_t kMaxFields = 16384;

struct Globals {
  std::uint16_t usagePage = 0;
  std::int64_t logicalMin = 0, logicalMax = 0;
  std::int64_t physicalMin = 0, physicalMax = 0;
  bool logicalMaxUnsignedCandidate = false;
  std::uint32_t logicalMaxRaw = 0;
  std::uint32_t physicalMaxRaw = 0;
  std::int32_t unitExponent = 0;
  std::uint32_t unit = 0;
  std::uint32_t reportSize = 0;
  std::uint32_t reportCount = 0;
  std::uint8_t reportId = 0;
};

struct Locals {
  std::vector<std::uint32_t> usages;
  bool haveMin = false;
  std::uint32_t usageMin = 0;
  void clear() {
    usages.clear();
    haveMin = false;
  }
};

std::string at(std::size_t offset, const std::string& problem) {
  return "byte " + std::to_string(offset) + ": " + problem;
}

std::int64_t signedValue(std::uint32_t raw, std::size_t size) {
  switch (size) {
    case 1: return static_cast<std::int8_t>(raw);
    case 2: return static_cast<std::int16_t>(raw);
    case 4: return static_cast<std::int32_t>(raw);
    default: return 0;
  }
}

std::int32_t clamp32(std::int64_t v) {
  return static_cast<std::int32_t>(std::clamp<std::int64_t>(v, INT32_MIN, INT32_MAX));
}

}  // namespace

std::vector<std::uint32_t> ReportDescriptor::applications() const {
  std::vector<std::uint32_t> out;
  for (const auto& c : collections) {
    if (c.parent < 0 && c.type == 1) {
      out.push_back(c.usage);
    }
  }
  return out;
}

std::size_t ReportDescriptor::reportBytes(ReportKind kind, std::uint8_t reportId) const {
  std::uint32_t bits = 0;
  for (const auto& f : fields) {
    if (f.kind == kind && f.reportId == reportId) {
      bits = std::max(bits, f.bitOffset + f.bitSize * f.count);
    }
  }
  return (bits + 7) / 8;
}

ReportDescriptor parseReportDescriptor(std::span<const std::uint8_t> bytes, const std::string& where) {
  ReportDescriptor desc;
  Globals g;
  std::vector<Globals> globalStack;
  Locals local;
  std::vector<int> open;  // collection indices currently open
  // Next free bit per (kind, report ID).
  std::map<std::pair<ReportKind, std::uint8_t>, std::uint32_t> nextBit;

  std::size_t i = 0;
  while (i < bytes.size()) {
    const std::size_t itemAt = i;
    const std::uint8_t prefix = bytes[i++];
    if (prefix == 0xFE) {  // long item: HID 1.11 defines none, so one means a broken descriptor
      if (i + 2 > bytes.size()) {
        throw InputError(where, at(itemAt, "truncated long item"));
      }
      const std::size_t len = bytes[i];
      if (i + 2 + len > bytes.size()) {
        throw InputError(where, at(itemAt, "truncated long item"));
      }
      throw InputError(where, at(itemAt, "long items are not supported (HID 1.11 defines none)"));
    }
    const std::size_t size = (prefix & 3U) == 3U ? 4 : (prefix & 3U);
    const unsigned type = (prefix >> 2) & 3U;
    const unsigned tag = prefix >> 4;
    if (i + size > bytes.size()) {
      throw InputError(
          where, at(itemAt, "truncated item (needs " + std::to_string(size) + " data bytes, " +
                                std::to_string(bytes.size() - i) + " left)"));
    }
    std::uint32_t raw = 0;
    for (std::size_t k = 0; k < size; ++k) {
      raw |= std::uint32_t{bytes[i + k]} << (8 * k);
    }
    i += size;
    const std::int64_t sval = signedValue(raw, size);

    if (type == 3) {
      throw InputError(where, at(itemAt, "reserved item type"));
    }
    if (type == 1) {  // global
      switch (tag) {
        case 0x0: g.usagePage = static_cast<std::uint16_t>(raw); break;
        case 0x1: g.logicalMin = sval; break;
        case 0x2: g.logicalMax = sval; g.logicalMaxRaw = raw; g.logicalMaxUnsignedCandidate = size < 4; break;
        case 0x3: g.physicalMin = sval; break;
        case 0x4: g.physicalMax = sval; g.physicalMaxRaw = raw; break;
        case 0x5:  // a 4-bit two's complement nibble by the spec; some devices send a full int
          g.unitExponent = raw <= 0xF ? (raw > 7 ? static_cast<std::int32_t>(raw) - 16 : static_cast<std::int32_t>(raw))
                                      : static_cast<std::int32_t>(sval);
          break;
        case 0x6: g.unit = raw; break;
        case 0x7:
          if (raw > kMaxReportSizeBits) {
            throw InputError(where, at(itemAt, "report size " + std::to_string(raw) +
                                                   " bits is absurd (at most 256)"));
          }
          g.reportSize = raw;
          break;
        case 0x8:
          if (raw == 0 || raw > 255) {
            throw InputError(where,
                             at(itemAt, "report ID " + std::to_string(raw) + " outside 1..255"));
          }
          // Fields declared before the first ID stay in report 0; tolerated, as Linux does.
          g.reportId = static_cast<std::uint8_t>(raw);
          desc.usesReportIds = true;
          break;
        case 0x9:
          if (raw > kMaxReportCount) {
            throw InputError(where, at(itemAt, "report count " + std::to_string(raw) +
                                                   " is absurd (at most 4096)"));
          }
          g.reportCount = raw;
          break;
        case 0xA:
          if (globalStack.size() >= kMaxStackDepth) {
            throw InputError(where, at(itemAt, "push nested too deep"));
          }
          globalStack.push_back(g);
          break;
        case 0xB:
          if (globalStack.empty()) {
            throw InputError(where, at(itemAt, "pop without push"));
          }
          g = globalStack.back();
          globalStack.pop_back();
          break;
        default: throw InputError(where, at(itemAt, "reserved global item tag " + std::to_string(tag)));
      }
      continue;
    }
    if (type == 2) {  // local
      const std::uint32_t u = size == 4 ? raw : usage(g.usagePage, static_cast<std::uint16_t>(raw));
      switch (tag) {
        case 0x0:
          if (local.usages.size() >= kMaxUsagesPerItem) {
            throw InputError(where, at(itemAt, "too many usages"));
          }
          local.usages.push_back(u);
          break;
        case 0x1: local.usageMin = u; local.haveMin = true; break;
        case 0x2: {
          if (!local.haveMin) {
            throw InputError(where, at(itemAt, "usage maximum without usage minimum"));
          }
          if (u < local.usageMin) {
            throw InputError(where, at(itemAt, "usage maximum below usage minimum"));
          }
          if (u - local.usageMin >= kMaxUsagesPerItem ||
              local.usages.size() + (u - local.usageMin) >= kMaxUsagesPerItem) {
            throw InputError(where, at(itemAt, "usage range too large"));
          }
          for (std::uint32_t v = local.usageMin; v <= u; ++v) {
            local.usages.push_back(v);
          }
          local.haveMin = false;
          break;
        }
        default: break;  // designators, strings, delimiters: no effect on the field map
      }
      continue;
    }
    // main
    switch (tag) {
      case 0x8: case 0x9: case 0xB: {
        const ReportKind kind = tag == 0x8 ? ReportKind::Input : tag == 0x9 ? ReportKind::Output : ReportKind::Feature;
        const std::uint64_t bits = std::uint64_t{g.reportSize} * g.reportCount;
        auto& next = nextBit[{kind, g.reportId}];
        if (next + bits > kMaxReportBits) {
          throw InputError(where, at(itemAt, "report " + std::to_string(g.reportId) + " exceeds " +
                                                 std::to_string(kMaxReportBits / 8) + " bytes"));
        }
        if (desc.fields.size() >= kMaxFields) {
          throw InputError(where, at(itemAt, "too many fields"));
        }
        HidField f;
        f.kind = kind;
        f.reportId = g.reportId;
        f.bitOffset = next;
        f.bitSize = g.reportSize;
        f.count = g.reportCount;
        f.flags = raw;
        std::int64_t lmax = g.logicalMax;
        // "25 ff" with a non-negative minimum means 255, not -1 (common; Linux reads it so too).
        if (g.logicalMin >= 0 && lmax < g.logicalMin && g.logicalMaxUnsignedCandidate) {
          lmax = g.logicalMaxRaw;
        }
        f.logicalMin = clamp32(g.logicalMin);
        f.logicalMax = clamp32(lmax);
        std::int64_t pmin = g.physicalMin, pmax = g.physicalMax;
        if (pmin >= 0 && pmax < pmin) {
          pmax = g.physicalMaxRaw;
        }
        if (pmin == 0 && pmax == 0) {
          pmin = f.logicalMin;
          pmax = f.logicalMax;
        }
        f.physicalMin = clamp32(pmin);
        f.physicalMax = clamp32(pmax);
        f.unitExponent = g.unitExponent;
        f.unit = g.unit;
        f.usages = std::move(local.usages);
        f.collection = open.empty() ? -1 : open.back();
        for (int c = f.collection; c >= 0;
             c = desc.collections[static_cast<std::size_t>(c)].parent) {
          if (desc.collections[static_cast<std::size_t>(c)].parent < 0) {
            f.application = desc.collections[static_cast<std::size_t>(c)].usage;
          }
        }
        next += static_cast<std::uint32_t>(bits);
        desc.fields.push_back(std::move(f));
        break;
      }
      case 0xA: {
        if (open.size() >= kMaxStackDepth) {
          throw InputError(where, at(itemAt, "collections nested too deep"));
        }
        HidCollection c;
        c.usage = local.usages.empty() ? 0 : local.usages.front();
        c.type = static_cast<std::uint8_t>(raw);
        c.parent = open.empty() ? -1 : open.back();
        desc.collections.push_back(c);
        open.push_back(static_cast<int>(desc.collections.size() - 1));
        break;
      }
      case 0xC:
        if (open.empty()) {
          throw InputError(where, at(itemAt, "end collection without an open collection"));
        }
        open.pop_back();
        break;
      case 0x0:
        if (prefix == 0x00) {
          break;  // trailing zero padding, seen on real devices
        }
        [[fallthrough]];
      default: throw InputError(where, at(itemAt, "reserved main item tag " + std::to_string(tag)));
    }
    local.clear();  // local items apply to the next main item only
  }
  if (!open.empty()) {
    throw InputError(
        where, "end of descriptor: " + std::to_string(open.size()) + " collection(s) left open");
  }
  if (desc.fields.empty()) {
    throw InputError(where, "descriptor declares no reports");
  }
  return desc;
}

namespace {
std::uint32_t extractBits(std::span<const std::uint8_t> payload, std::uint32_t bitOffset, std::uint32_t bitSize) {
  std::uint64_t v = 0;
  for (std::uint32_t b = 0; b < bitSize; ++b) {
    const std::uint32_t bit = bitOffset + b;
    if ((payload[bit / 8] >> (bit % 8)) & 1U) {
      v |= std::uint64_t{1} << b;
    }
  }
  return static_cast<std::uint32_t>(v);
}

double toPhysical(const HidField& f, std::int32_t v) {
  const double lspan = double(f.logicalMax) - double(f.logicalMin);
  const double pspan = double(f.physicalMax) - double(f.physicalMin);
  const double scaled = lspan == 0.0 ? double(v)
                                     : double(f.physicalMin) + (double(v) - double(f.logicalMin)) * pspan / lspan;
  return f.unitExponent == 0 ? scaled : scaled * std::pow(10.0, f.unitExponent);
}
}  // namespace

std::vector<UsageValue> decodeInputReport(const ReportDescriptor& desc, std::span<const std::uint8_t> report,
                                          const std::string& where) {
  if (report.empty()) {
    throw InputError(where, "empty report");
  }
  std::uint8_t id = 0;
  std::span<const std::uint8_t> payload = report;
  if (desc.usesReportIds) {
    id = report[0];
    payload = report.subspan(1);
  }
  const std::size_t need = desc.reportBytes(ReportKind::Input, id);
  if (need == 0) {
    throw InputError(where, "input report ID " + std::to_string(id) + " is not declared");
  }
  if (payload.size() < need) {
    throw InputError(where, "input report " + std::to_string(id) + " has " +
                                std::to_string(payload.size()) +
                                " payload bytes, the descriptor declares " + std::to_string(need));
  }
  std::vector<UsageValue> out;
  for (const auto& f : desc.fields) {
    // Elements wider than 32 bits (serial numbers, vendor blobs) carry no tool usage: skipped.
    if (f.kind != ReportKind::Input || f.reportId != id || f.isConstant() || f.bitSize == 0 ||
        f.bitSize > 32) {
      continue;
    }
    for (std::uint32_t e = 0; e < f.count; ++e) {
      std::uint32_t raw = extractBits(payload, f.bitOffset + e * f.bitSize, f.bitSize);
      std::int32_t v = 0;
      if (f.isSigned() && f.bitSize < 32 && ((raw >> (f.bitSize - 1)) & 1U)) {
        v = static_cast<std::int32_t>(std::int64_t{raw} - (std::int64_t{1} << f.bitSize));
      } else {
        v = static_cast<std::int32_t>(raw);
      }
      UsageValue uv;
      uv.logicalMin = f.logicalMin;
      uv.logicalMax = f.logicalMax;
      uv.unit = f.unit;
      uv.application = f.application;
      uv.reportId = id;
      uv.relative = f.isRelative();
      if (f.isVariable()) {
        uv.usage = f.usages.empty() ? 0 : f.usages[std::min<std::size_t>(e, f.usages.size() - 1)];
        uv.value = v;
        uv.physical = toPhysical(f, v);
        out.push_back(uv);
      } else {
        const std::int64_t index = std::int64_t{v} - f.logicalMin;
        if (index < 0 || index >= static_cast<std::int64_t>(f.usages.size())) {
          continue;  // "no event"
        }
        uv.usage = f.usages[static_cast<std::size_t>(index)];
        if ((uv.usage & 0xFFFFU) == 0) {
          continue;  // usage ID 0 = no control active
        }
        uv.value = 1;
        uv.physical = 1.0;
        out.push_back(uv);
      }
    }
  }
  return out;
}

std::string usageName(std::uint32_t u) {
  const std::uint16_t page = usagePage(u);
  const std::uint16_t id = static_cast<std::uint16_t>(u & 0xFFFFU);
  char buf[32];
  auto hex = [&](unsigned v) {
    std::snprintf(buf, sizeof buf, "0x%04x", v);
    return std::string(buf);
  };
  static const std::map<std::uint16_t, const char*> pages = {
      {0x01, "Generic Desktop"}, {0x07, "Keyboard"}, {0x08, "LED"}, {0x09, "Button"},
      {0x0C, "Consumer"}, {0x0D, "Digitizer"}, {0xFF0D, "Wacom Digitizer"}};
  static const std::map<std::uint32_t, const char*> names = {
      {usage(1, 0x01), "Pointer"}, {usage(1, 0x02), "Mouse"}, {usage(1, 0x04), "Joystick"},
      {usage(1, 0x05), "Gamepad"}, {usage(1, 0x06), "Keyboard"}, {usage(1, 0x08), "Multi-axis Controller"},
      {usage(1, 0x30), "X"}, {usage(1, 0x31), "Y"}, {usage(1, 0x32), "Z"}, {usage(1, 0x33), "Rx"},
      {usage(1, 0x34), "Ry"}, {usage(1, 0x35), "Rz"}, {usage(1, 0x38), "Wheel"},
      {usage(0x0D, 0x01), "Digitizer"}, {usage(0x0D, 0x02), "Pen"}, {usage(0x0D, 0x04), "Touch Screen"},
      {usage(0x0D, 0x05), "Touch Pad"}, {usage(0x0D, 0x20), "Stylus"}, {usage(0x0D, 0x22), "Finger"},
      {usage(0x0D, 0x30), "Tip Pressure"}, {usage(0x0D, 0x32), "In Range"}, {usage(0x0D, 0x3C), "Invert"},
      {usage(0x0D, 0x3D), "X Tilt"}, {usage(0x0D, 0x3E), "Y Tilt"}, {usage(0x0D, 0x42), "Tip Switch"},
      {usage(0x0D, 0x44), "Barrel Switch"}, {usage(0x0D, 0x45), "Eraser"}, {usage(0x0D, 0x5A), "Secondary Barrel Switch"}};
  const auto p = pages.find(page);
  std::string out = p != pages.end() ? p->second : hex(page);
  const auto n = names.find(u);
  if (n != names.end()) {
    return out + "/" + n->second;
  }
  if (page == 0x09) {
    return out + "/" + std::to_string(id);
  }
  return out + "/" + hex(id);
}

}  // namespace ablate::devices
