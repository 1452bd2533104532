// libFuzzer target for the descriptor parser, the report decoder, the tool mappers and the
// hid-recorder text parser. Input: byte 0 selects the mode; in mode 0, bytes 1-2 (little
// endian) give the descriptor length, the descriptor follows, then one input report.
// Any exception other than InputError, any crash or sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "ablate/devices/hid_descriptor.hpp"
#include "ablate/devices/hid_files.hpp"
#include "ablate/devices/hid_tool.hpp"
#include "ablate/error.hpp"

using namespace ablate::devices;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::span<const std::uint8_t> in(data, size);
  if ((in[0] & 1U) != 0) {  // text: hid-recorder lines
    try {
      (void)parseHidRecorder(std::string(in.begin() + 1, in.end()), "fuzz");
    } catch (const ablate::InputError&) {
    }
    return 0;
  }
  if (size < 3) return 0;
  const std::size_t n = std::min<std::size_t>(in[1] | (std::size_t{in[2]} << 8), size - 3);
  const auto descriptor = in.subspan(3, n);
  const auto report = in.subspan(3 + n);
  try {
    // The Wacom quirk id when bit 1 is set, so its vendor-byte decoder is fuzzed too.
    std::optional<DeviceIdentity> id;
    if ((in[0] & 2U) != 0) id = DeviceIdentity{0x056a, 0x0081, ""};
    const HidDecoder dec(parseReportDescriptor(descriptor, "fuzz"), id);
    (void)dec.descriptor().applications();
    for (const auto role : {DeviceRole::Pen, DeviceRole::SixDof, DeviceRole::Pedal, dec.role()}) {
      HidToolMapper mapper(role, ToolMapping{});
      try {
        mapper.apply(dec.decode(report, "fuzz"));
      } catch (const ablate::InputError&) {
      }
      (void)mapper.advance(0.01);
    }
  } catch (const ablate::InputError&) {
  }
  return 0;
}
