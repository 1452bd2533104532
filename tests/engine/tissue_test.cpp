#include "ablate/tissue.hpp"

#include <gtest/gtest.h>

#include "ablate/error.hpp"

using namespace ablate;

namespace {
TissueRules rules() {
  TissueRules r;
  r.table.tissues = {{"air", 0, 0, false},
                     {"soft", 0.1, 1000, false},
                     {"bone", 0.01, 1e6, false},
                     {"tumour", 0.1, 800, false}};
  r.huRules = {{-1024, -200, 0}, {-199, 300, 1}, {301, 3000, 2}};
  r.labelRules = {{7, 3}};
  return r;
}
}  // namespace

TEST(Tissue, ClassifiesByHuRangeAndLabelWins) {
  Grid g;
  g.size = {5, 1, 1};
  HuVolume ct(g, std::vector<std::int16_t>{-1000, 40, 1200, 40, 32000});
  LabelVolume labels(g, std::vector<std::uint8_t>{0, 0, 7, 7, 0});
  const ClassVolume c = classify(ct, &labels, rules());
  EXPECT_EQ(c[0], 0);  // air
  EXPECT_EQ(c[1], 1);  // soft
  EXPECT_EQ(c[2], 3);  // bone HU but labelled tumour: label wins
  EXPECT_EQ(c[3], 3);
  EXPECT_EQ(c[4], 0);  // no rule matches: class 0
  const ClassVolume noLabels = classify(ct, nullptr, rules());
  EXPECT_EQ(noLabels[2], 2);
}

TEST(Tissue, RangeBoundsAreInclusive) {
  Grid g;
  g.size = {4, 1, 1};
  HuVolume ct(g, std::vector<std::int16_t>{-200, -199, 300, 301});
  const ClassVolume c = classify(ct, nullptr, rules());
  EXPECT_EQ(c[0], 0);
  EXPECT_EQ(c[1], 1);
  EXPECT_EQ(c[2], 1);
  EXPECT_EQ(c[3], 2);
}

TEST(Tissue, RejectsNegativeAttenuationAndThreshold) {
  TissueRules r = rules();
  r.table.tissues[1].attenuationPerMm = -0.1;
  try {
    r.validate("tissues");
    FAIL() << "negative attenuation accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.where().find("attenuationPerMm"), std::string::npos) << e.what();
  }
  r = rules();
  r.table.tissues[2].thresholdJPerMl = -1;
  try {
    r.validate("tissues");
    FAIL() << "negative threshold accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.where().find("thresholdJPerMl"), std::string::npos) << e.what();
  }
  r = rules();
  r.huRules.push_back({0, 10, 9});
  EXPECT_THROW(r.validate("tissues"), InputError);
}

TEST(Tissue, LabelMapOnAnotherGridIsRejected) {
  Grid g;
  g.size = {2, 2, 2};
  Grid other = g;
  other.spacingMm = {2, 2, 2};
  HuVolume ct(g, std::int16_t{0});
  LabelVolume labels(other, std::uint8_t{0});
  EXPECT_THROW(classify(ct, &labels, rules()), InputError);
}

TEST(Tissue, PiecewiseLinearInterpolatesAndClamps) {
  PiecewiseLinear f{{{-100.0, 0.0}, {0.0, 1.0}, {100.0, 0.5}}};
  EXPECT_DOUBLE_EQ(f(-200.0), 0.0);
  EXPECT_DOUBLE_EQ(f(-50.0), 0.5);
  EXPECT_DOUBLE_EQ(f(0.0), 1.0);
  EXPECT_DOUBLE_EQ(f(50.0), 0.75);
  EXPECT_DOUBLE_EQ(f(1e9), 0.5);
}
