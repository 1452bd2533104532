// Classification (ablate/classification.hpp) and the one piecewise-linear evaluator: the
// tables the CPU renderer reads and the GPU viewer uploads, against their definitions.
#include <array>
#include <cstdint>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "ablate/classification.hpp"
#include "ablate/piecewise_linear.hpp"
#include "ablate/render.hpp"

namespace ablate {
namespace {

using render::ScalarPoint;
using render::TransferFunction;

TEST(Classification, ScalarAndColourCurvesInterpolateTheSameSegments) {
  TransferFunction tf = TransferFunction::semiTransparent();
  tf.colorOverHu = {
      {-100.0, {0.0F, 0.0F, 0.0F}}, {0.0, {1.0F, 0.5F, 0.25F}}, {100.0, {0.5F, 0.5F, 0.5F}}};
  tf.baselineOverHu = {{-100.0, 0.0}, {0.0, 1.0}, {100.0, 0.5}};
  for (double hu = -150.0; hu <= 150.0; hu += 12.5) {
    // The red channel and the baseline follow the same knots: one evaluator, two value types.
    EXPECT_NEAR(tf.color(hu).r, tf.baseline(hu), 1e-6) << hu;
  }
  EXPECT_EQ(tf.color(-1e9), glm::vec3(0.0F));
  EXPECT_EQ(tf.color(1e9), glm::vec3(0.5F));
  EXPECT_DOUBLE_EQ(tf.baseline(50.0), 0.75);
  const std::vector<ScalarPoint> none;
  EXPECT_EQ(evalPiecewiseLinear(
                none, 1.0, [](const ScalarPoint& p) { return p.x; },
                [](const ScalarPoint& p) { return p.y; }, -7.0),
            -7.0);
}

TEST(Classification, OpacityTableIsTheStepCorrectedOpacity) {
  const TransferFunction tf = TransferFunction::semiTransparent();
  for (const double step : {0.5, 1.0, 2.0}) {
    const render::OpacityTable t = render::opacityTable(tf, step);
    for (int i = 0; i < render::kOpacityLut; i += 37) {
      const double a1 = tf.opacity(double(i) / (255.0 * render::kOpacityScale));
      EXPECT_EQ(t.alpha[std::size_t(i)], float(1.0 - std::pow(1.0 - a1, step))) << i;
    }
    // A brick is visible exactly when some density up to its maximum + 1 has opacity.
    for (int d = 0; d < 256; ++d) {
      bool any = false;
      for (int i = 0; i < (d + 1) * render::kOpacityScale + 1 && i < render::kOpacityLut; ++i) {
        any = any || t.alpha[std::size_t(i)] > 0.0F;
      }
      EXPECT_EQ(t.brickVisible[std::size_t(d)] != 0, any) << d;
    }
  }
}

TEST(Classification, ColourIndexRoundsToTheNearestHuAndClamps) {
  EXPECT_EQ(render::colorIndex(float(render::kColorLo)), 0);
  EXPECT_EQ(render::colorIndex(-3.4F), -3 - render::kColorLo);
  EXPECT_EQ(render::colorIndex(-3.6F), -4 - render::kColorLo);
  EXPECT_EQ(render::colorIndex(12.5F), 13 - render::kColorLo);
  EXPECT_EQ(render::colorIndex(-30000.0F), 0);
  EXPECT_EQ(render::colorIndex(30000.0F), render::kColorLut - 1);
  const TransferFunction tf = TransferFunction::opaqueSurface();
  const render::ColorTable c = render::colorTable(tf);
  EXPECT_EQ(c[std::size_t(render::colorIndex(80.0F))], tf.color(80.0));
}

TEST(Classification, BaselineByteIndexesHuPlus32768) {
  std::vector<std::uint8_t> lut(65536);
  for (std::size_t i = 0; i < lut.size(); ++i) {
    lut[i] = std::uint8_t(i * 7U);
  }
  for (const int hu : {-32768, -1024, -1, 0, 1, 400, 32767}) {
    EXPECT_EQ(render::baselineByte(lut.data(), std::int16_t(hu)), lut[std::size_t(hu + 32768)])
        << hu;
  }
}

// The ray-start jitter is a fraction of a step, spread evenly over [0, 1) (a 16-bin histogram
// over 256² pixels within 5 % of flat), different for neighbours and for another seed.
TEST(Classification, RayJitterIsAnEvenFractionPerPixel) {
  std::array<int, 16> bins{};
  int sameAsRight = 0, sameOtherSeed = 0;
  for (std::uint32_t y = 0; y < 256; ++y) {
    for (std::uint32_t x = 0; x < 256; ++x) {
      const float j = render::rayJitter(x, y, 7U);
      ASSERT_GE(j, 0.0F);
      ASSERT_LT(j, 1.0F);
      ++bins[std::size_t(j * 16.0F)];
      sameAsRight += j == render::rayJitter(x + 1, y, 7U) ? 1 : 0;
      sameOtherSeed += j == render::rayJitter(x, y, 8U) ? 1 : 0;
    }
  }
  for (const int b : bins) {
    EXPECT_NEAR(double(b), 65536.0 / 16.0, 0.05 * 65536.0 / 16.0);
  }
  EXPECT_LT(sameAsRight, 10);
  EXPECT_LT(sameOtherSeed, 10);
  static_assert(render::rayJitter(3, 5, 11) == render::rayJitter(3, 5, 11));
}

}  // namespace
}  // namespace ablate
