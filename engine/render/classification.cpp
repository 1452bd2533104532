// The classification tables of classification.hpp, built from a transfer function.
#include "ablate/classification.hpp"

#include <cmath>

#include "ablate/render.hpp"

namespace ablate::render {

std::vector<std::uint8_t> baselineLut(const TransferFunction& tf) {
  std::vector<std::uint8_t> lut(65536);
  for (int h = 0; h < 65536; ++h) {
    lut[std::size_t(h)] = std::uint8_t(std::lround(255.0 * tf.baseline(double(h - 32768))));
  }
  return lut;
}

OpacityTable opacityTable(const TransferFunction& tf, double stepVoxels) {
  OpacityTable t;
  for (int i = 0; i < kOpacityLut; ++i) {
    const double a1 = tf.opacity(double(i) / (255.0 * kOpacityScale));
    t.alpha[std::size_t(i)] = float(1.0 - std::pow(1.0 - a1, stepVoxels));
  }
  for (int i = 0; i < kOpacityLut && t.firstPositive == kOpacityLut; ++i) {
    if (t.alpha[std::size_t(i)] > 0.0F) {
      t.firstPositive = i;
    }
  }
  // A brick whose corner maximum is d yields densities below d + 1 (rounding margin).
  for (int d = 0; d < 256; ++d) {
    t.brickVisible[std::size_t(d)] = (d + 1) * kOpacityScale >= t.firstPositive ? 1 : 0;
  }
  return t;
}

ColorTable colorTable(const TransferFunction& tf) {
  ColorTable t{};
  for (int i = 0; i < kColorLut; ++i) {
    t[std::size_t(i)] = tf.color(double(kColorLo + i));
  }
  return t;
}

SpecularTable specularTable(const Phong& phong) {
  SpecularTable t{};
  for (int i = 0; i <= kSpecLut; ++i) {
    t[std::size_t(i)] = phong.specular * std::pow(float(i) / float(kSpecLut), phong.shininess);
  }
  return t;
}

MixWeights gradientMixWeights(const TissueTable& tissues, double lengthMm) {
  MixWeights w{};
  for (std::size_t c = 0; c < tissues.tissues.size() && c < w.size(); ++c) {
    w[c] = float(std::exp(-tissues.tissues[c].attenuationPerMm * lengthMm));
  }
  return w;
}

}  // namespace ablate::render
