// Real CT from ../shared/data/ct: geometry, HU ranges and label alignment.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "ablate/io.hpp"
#include "ablate/lesion.hpp"
#include "shared_data.hpp"

using ablate::testing::sharedPath;

TEST(SharedCt, TotalSegmentatorPairLoadsWithLiverAboutOneLitre) {
  ABLATE_REQUIRE_SHARED("data/ct/totalseg-abdomen-3mm");
  const auto ct =
      ablate::io::readCt(sharedPath("data/ct/totalseg-abdomen-3mm/example_ct_sm.nii.gz"));
  EXPECT_EQ(ct.grid().size, glm::ivec3(122, 101, 30));
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(ct.grid().spacingMm[a], 3.0, 1e-4);
  }
  const auto [lo, hi] = std::minmax_element(ct.values().begin(), ct.values().end());
  EXPECT_EQ(*lo, -1100);
  EXPECT_EQ(*hi, 1207);
  const auto seg = ablate::io::readLabels(
      sharedPath("data/ct/totalseg-abdomen-3mm/example_seg.nii.gz"), ct.grid());
  const auto native =
      ablate::io::readLabels(sharedPath("data/ct/totalseg-abdomen-3mm/example_seg.nii.gz"));
  // One grid and one affine: resampling must be the identity.
  EXPECT_TRUE(std::equal(native.labels.values().begin(), native.labels.values().end(),
                         seg.labels.values().begin()));
  std::size_t liver = 0;
  double sumHu = 0.0;
  for (std::size_t i = 0; i < ct.size(); ++i) {
    if (seg.labels[i] == 5) {
      ++liver;
      sumHu += ct[i];
    }
  }
  const double litres = double(liver) * ct.grid().voxelVolumeMl() * 1e-3;
  EXPECT_GT(litres, 0.8);
  EXPECT_LT(litres, 1.2);
  EXPECT_NEAR(sumHu / double(liver), 45.0, 10.0);
}

TEST(SharedCt, DcmqiDicomSlicesAndNrrdSegmentationAlignVoxelForVoxel) {
  ABLATE_REQUIRE_SHARED("data/ct/dcmqi-liver-3slice");
  const auto ct = ablate::io::readCt(sharedPath("data/ct/dcmqi-liver-3slice/ct-3slice"));
  const ablate::Grid& g = ct.grid();
  EXPECT_EQ(g.size, glm::ivec3(512, 512, 3));
  EXPECT_NEAR(g.spacingMm.x, 0.810547, 1e-6);
  EXPECT_NEAR(g.spacingMm.y, 0.810547, 1e-6);
  EXPECT_NEAR(g.spacingMm.z, 1.0, 1e-6);
  const auto [lo, hi] = std::minmax_element(ct.values().begin(), ct.values().end());
  EXPECT_EQ(*lo, -3024);
  EXPECT_EQ(*hi, 1381);
  const auto native =
      ablate::io::readLabels(sharedPath("data/ct/dcmqi-liver-3slice/liver_seg.nrrd"));
  const ablate::Grid& lg = native.labels.grid();
  EXPECT_EQ(lg.size, g.size);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(lg.originMm[a], g.originMm[a], 1e-4) << a;
    EXPECT_NEAR(lg.spacingMm[a], g.spacingMm[a], 1e-6) << a;
    for (int b = 0; b < 3; ++b) {
      EXPECT_NEAR(lg.direction[a][b], g.direction[a][b], 1e-9);
    }
  }
  const auto onCt =
      ablate::io::readLabels(sharedPath("data/ct/dcmqi-liver-3slice/liver_seg.nrrd"), g);
  EXPECT_TRUE(std::equal(native.labels.values().begin(), native.labels.values().end(),
                         onCt.labels.values().begin()));
  std::size_t n = 0;
  double sumHu = 0.0;
  for (std::size_t i = 0; i < ct.size(); ++i) {
    if (onCt.labels[i] != 0) {
      ++n;
      sumHu += ct[i];
    }
  }
  ASSERT_GT(n, 1000U);
  EXPECT_GT(sumHu / double(n), 20.0);  // liver parenchyma, not air or the -3024 padding
  EXPECT_LT(sumHu / double(n), 200.0);
}

TEST(SharedCt, LesionPlantedInRealLiverTakesContrastFromItsSurroundings) {
  ABLATE_REQUIRE_SHARED("data/ct/totalseg-abdomen-3mm");
  auto ct = ablate::io::readCt(sharedPath("data/ct/totalseg-abdomen-3mm/example_ct_sm.nii.gz"));
  auto seg = ablate::io::readLabels(sharedPath("data/ct/totalseg-abdomen-3mm/example_seg.nii.gz"),
                                    ct.grid());
  // Centre of mass of the liver.
  glm::dvec3 c(0.0);
  std::size_t n = 0;
  for (std::size_t i = 0; i < ct.size(); ++i) {
    if (seg.labels[i] == 5) {
      c += ct.grid().indexToWorld(glm::dvec3(ct.grid().indexOf(i)));
      ++n;
    }
  }
  c /= double(n);
  const auto before = ct;
  ablate::LesionSpec s;
  s.centerMm = c;
  s.radiiMm = {12.0, 12.0, 12.0};
  s.label = 200;
  const std::size_t planted = ablate::plantLesion(ct, seg.labels, s);
  EXPECT_GT(planted, 0U);
  // The surroundings' median M, over the ring plantLesion samples: from the smooth edge's
  // outer side (0.75 mm out) to max(3 mm, two voxel diagonals) beyond it.
  const auto& g = ct.grid();
  const double edgeOutMm = 0.5 * s.edgeMm;
  const double ringMm = std::max(3.0, 2.0 * glm::length(g.spacingMm));
  std::vector<double> ring;
  for (std::size_t i = 0; i < ct.size(); ++i) {
    const double d = glm::length(g.indexToWorld(glm::dvec3(g.indexOf(i))) - c) - 12.0;
    if (d > edgeOutMm && d <= edgeOutMm + ringMm) ring.push_back(double(before[i]));
  }
  ASSERT_FALSE(ring.empty());
  std::nth_element(ring.begin(), ring.begin() + std::ptrdiff_t(ring.size() / 2), ring.end());
  const double medianHu = ring[ring.size() / 2];
  // Deep inside (past the smooth edge) a voxel becomes M + contrast + ½·(old − M), rounded:
  // 2·new − old = M + 2·contrast, within the rounding of new (±½ HU, so ±1 here).
  std::size_t deep = 0;
  for (std::size_t i = 0; i < ct.size(); ++i) {
    const double d = glm::length(g.indexToWorld(glm::dvec3(g.indexOf(i))) - c) - 12.0;
    if (d <= -edgeOutMm) {
      ++deep;
      EXPECT_EQ(seg.labels[i], 200);
      EXPECT_NEAR(2.0 * double(ct[i]) - double(before[i]), medianHu + 2.0 * s.contrastHu, 1.0)
          << "voxel " << i;
    }
  }
  ASSERT_GT(deep, 0U);
  EXPECT_EQ(s.contrastHu, -40.0);  // the default this test was written for
}
