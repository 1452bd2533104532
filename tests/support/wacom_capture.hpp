#pragma once
// The shared Wacom Graphire capture (data/hid/wacom_pen_tablet_056a_0081) decoded by hand,
// independently of the devices layer's decoder: what a session must see from each report.
#include <glm/glm.hpp>

#include "ablate/devices/device.hpp"

namespace ablate::testing {

constexpr const char* kWacomCapture = "data/hid/wacom_pen_tablet_056a_0081/recording.hid";

// The pen as the capture's report 3 says (flags, X le16 of 16704, Y le16 of 12064, pressure
// 9 bits of 511), on the default plane: x −100 + 200·X/16704, y −75 + 150·Y/12064, pushed
// 40·pressure/511 mm along the normal +z.
struct Pen {
  bool inRange = false, tip = false;
  glm::dvec3 tipMm{0.0};
};
inline Pen decodeByHand(const devices::RawReport& r) {
  Pen p;
  const auto& b = r.bytes;
  if (b.size() < 8 || b[0] != 3) return p;
  const int tool = (b[1] >> 5) & 3;
  p.inRange = (b[1] & 0x10) != 0 && tool < 2;
  if (!p.inRange) return p;
  const int x = b[2] | (b[3] << 8), y = b[4] | (b[5] << 8), pressure = b[6] | ((b[1] & 0x08) << 5);
  p.tip = (b[1] & 0x01) != 0;
  p.tipMm = {-100.0 + 200.0 * x / 16704.0, -75.0 + 150.0 * y / 12064.0, 40.0 * pressure / 511.0};
  return p;
}

}  // namespace ablate::testing
