#pragma once
// Classification, the one definition the CPU renderer uses and the GPU viewer uploads: a
// voxel's derived bytes (baseline density of its HU, lowered by its fill) and the lookup
// tables a ray march reads per sample (opacity over density, colour over HU, the specular
// term, the weight of V_O's gradient per tissue class).
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/deposition.hpp"
#include "ablate/tissue.hpp"

namespace ablate::render {

struct TransferFunction;  // render.hpp
struct Phong;             // render.hpp

// Table sizes and index offsets, shared with the GPU shader (which gets them as constants).
inline constexpr int kOpacityScale = 8;  // opacity entries per density byte step
inline constexpr int kOpacityLut = 255 * kOpacityScale + 2;
inline constexpr int kColorLo = -1024;  // HU of colour entry 0
inline constexpr int kColorLut = 4096;
inline constexpr int kSpecLut = 1024;  // specular entries over n·l in [0, 1], plus one

// baseline(V_O) as a byte per HU (index HU + 32768).
[[nodiscard]] std::vector<std::uint8_t> baselineLut(const TransferFunction& tf);
// The baseline byte of `hu`: HU + 32768 as an unsigned 16-bit index (flipping the sign bit).
[[nodiscard]] inline std::uint8_t baselineByte(const std::uint8_t* lut, std::int16_t hu) {
  return lut[std::uint16_t(std::uint16_t(hu) ^ 0x8000U)];
}

struct DerivedVoxel {
  std::uint8_t density = 0;  // baseline · (1 − fill), 0..255
  std::uint8_t fill = 0;     // 0: cannot take up energy (air); 1..254: fill 0..1; 255: ablated
};
// std::lround for |x| < 2^52, inline and without the libm call: the truncation and the
// remainder x − trunc(x) are exact there (Sterbenz), so halves round away from zero as lround
// rounds them, bit for bit.
[[nodiscard]] constexpr long roundHalfAway(double x) {
  const auto r = static_cast<long>(x);
  const double rem = x - static_cast<double>(r);
  return r + (rem >= 0.5 ? 1 : 0) - (rem <= -0.5 ? 1 : 0);
}
// The energy-derived bytes of voxel `v` with baseline byte `base` (OpacitySource::Energy):
//   fill f = AblationState::fill(v),  density = lround(base · (1 − f)),
//   fill byte = 255 if ablated, 0 if the threshold is 0, else 1 + min(253, lround(f · 253)).
// Written out here (AblationState::fill is not inline) because renderers call it for every
// voxel of every changed brick; tests check it against that formula.
[[nodiscard]] inline DerivedVoxel deriveVoxel(const AblationState& state, std::size_t v,
                                              std::uint8_t base) {
  const double t = state.thresholdJ(v);
  const bool hasThreshold = t > 0.0;
  const double f = hasThreshold ? std::min(1.0, state.energyJ(v) / t) : 1.0;
  DerivedVoxel d;
  d.density = std::uint8_t(roundHalfAway(double(base) * (1.0 - f)));
  d.fill = state.ablated(v)
               ? 255
               : (hasThreshold ? std::uint8_t(1 + std::min(253L, roundHalfAway(f * 253.0))) : 0);
  return d;
}

// Per-sample opacity over the trilinear density (in bytes) · kOpacityScale, corrected for the
// sample step: alpha = 1 − (1 − opacity)^stepVoxels.
struct OpacityTable {
  std::array<float, kOpacityLut> alpha{};
  int firstPositive = kOpacityLut;               // the first entry with alpha > 0
  std::array<std::uint8_t, 256> brickVisible{};  // some density <= this byte value has alpha > 0
};
[[nodiscard]] OpacityTable opacityTable(const TransferFunction& tf, double stepVoxels);
// Colour of HU kColorLo + i (post-classified on the interpolated HU).
using ColorTable = std::array<glm::vec3, kColorLut>;
[[nodiscard]] ColorTable colorTable(const TransferFunction& tf);
// specular · (i / kSpecLut)^shininess.
using SpecularTable = std::array<float, kSpecLut + 1>;
[[nodiscard]] SpecularTable specularTable(const Phong& phong);
// Per tissue class: the weight exp(−μ · lengthMm) of V_O's gradient (0 for unused classes).
using MixWeights = std::array<float, 256>;
[[nodiscard]] MixWeights gradientMixWeights(const TissueTable& tissues, double lengthMm);

// The fraction of a step in [0, 1) by which pixel (x, y)'s samples are shifted along its ray
// (RenderSettings::jitter): an integer hash of the pixel and the seed, its top 24 bits as a
// float, so the GPU viewer computes the same value in 32-bit arithmetic.
[[nodiscard]] constexpr float rayJitter(std::uint32_t x, std::uint32_t y, std::uint32_t seed) {
  std::uint32_t h = (x * 0x8DA6B343U) ^ (y * 0xD8163841U) ^ seed;
  h ^= h >> 16;
  h *= 0x7FEB352DU;
  h ^= h >> 15;
  h *= 0x846CA68BU;
  h ^= h >> 16;
  return float(h >> 8) * (1.0F / 16777216.0F);
}

// The table entries a sample reads.
[[nodiscard]] inline int opacityIndex(float densityByte) {
  return int(densityByte * float(kOpacityScale));
}
// Rounded to the nearest HU: truncation of a positive value is its floor (hu is an
// interpolation of int16 values, so the offset keeps it positive).
[[nodiscard]] inline int colorIndex(float hu) {
  return std::clamp(int(hu + (0.5F + 32768.0F)) - (32768 + kColorLo), 0, kColorLut - 1);
}
[[nodiscard]] inline int specularIndex(float nDotL) {
  return int(nDotL * float(kSpecLut));
}

}  // namespace ablate::render
