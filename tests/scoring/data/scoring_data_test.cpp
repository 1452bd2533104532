// The score on real labels: a tumour planted in the liver of TotalSegmentator's abdominal CT
// (3 mm voxels), ablated with a planned 6 mm margin, next to real vessels.
#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkNiftiImageIO.h>

#include "ablate/scoring.hpp"
#include "scoring_support.hpp"
#include "shared_data.hpp"

namespace ablate {
namespace {

constexpr const char* kSeg = "data/ct/totalseg-abdomen-3mm/example_seg.nii.gz";

Volume<std::uint8_t> readLabels(const std::string& path) {
  using Image = itk::Image<std::uint8_t, 3>;
  auto reader = itk::ImageFileReader<Image>::New();
  reader->SetImageIO(itk::NiftiImageIO::New());
  reader->SetFileName(path);
  reader->Update();
  const Image* img = reader->GetOutput();
  Grid g;
  const auto size = img->GetLargestPossibleRegion().GetSize();
  for (int a = 0; a < 3; ++a) {
    g.size[a] = int(size[a]);
    g.spacingMm[a] = img->GetSpacing()[a];
    g.originMm[a] = img->GetOrigin()[a];
    for (int b = 0; b < 3; ++b) {
      g.direction[b][a] = img->GetDirection()(a, b);  // column b is index axis b
    }
  }
  const std::uint8_t* p = img->GetBufferPointer();
  return {g, std::vector<std::uint8_t>(p, p + g.voxelCount())};
}

TEST(ScoreRealLabels, PlantedLiverTumourWithPlannedMargin) {
  ABLATE_REQUIRE_SHARED(kSeg);
  const Volume<std::uint8_t> labels = readLabels(testing::sharedPath(kSeg).string());
  const Grid& g = labels.grid();
  const Mask liver = labelMask(labels, 5);
  const double voxelMl = g.voxelVolumeMl();

  // Plant a 12 mm tumour at the liver voxel nearest the liver's centroid, clipped to the liver.
  glm::dvec3 centroid(0.0);
  std::size_t n = 0;
  for (std::size_t v = 0; v < liver.size(); ++v) {
    if (liver[v] != 0) {
      centroid += g.indexToWorld(glm::dvec3(g.indexOf(v)));
      ++n;
    }
  }
  ASSERT_GT(double(n) * voxelMl, 500.0);  // the README's "about 1 L" of liver
  centroid /= double(n);
  Mask tumour = testing::sphereMask(g, centroid, 12.0);
  std::size_t sphereVoxels = 0;
  for (std::size_t v = 0; v < tumour.size(); ++v) sphereVoxels += tumour[v] != 0 ? 1 : 0;
  for (std::size_t v = 0; v < tumour.size(); ++v)
    tumour[v] = tumour[v] != 0 && liver[v] != 0 ? 1 : 0;

  const double plannedMm = 6.0;
  const Mask zone = testing::unite(tumour, marginShell(tumour, plannedMm));
  const std::map<std::string, Mask> critical{{"aorta", labelMask(labels, 52)},
                                             {"inferior_vena_cava", labelMask(labels, 63)},
                                             {"portal_vein", labelMask(labels, 64)},
                                             {"liver", liver}};
  ScoreOptions o;
  o.marginMm = 3.0;
  const Score s = scoreAblation(tumour, zone, critical, o);
  // Exact: the score counts the tumour mask's voxels, counted here by brute force.
  std::size_t tumourVoxels = 0;
  for (std::size_t v = 0; v < tumour.size(); ++v) tumourVoxels += tumour[v] != 0 ? 1 : 0;
  EXPECT_DOUBLE_EQ(s.tumourMl, double(tumourVoxels) * voxelMl);
  // Closed form: 4/3·π·(12 mm)³ = 7.24 mL. A lattice sphere 4 voxels (12 mm / 3 mm) in radius
  // holds 253 to 286 voxels over all offsets of its centre (94 % to 107 % of 4/3·π·4³): 8 %
  // covers the voxelisation. The liver's surface clips part of it (269 voxels to 220 here).
  const double sphereMl = 4.0 / 3.0 * M_PI * 12.0 * 12.0 * 12.0 * 1e-3;
  EXPECT_NEAR(double(sphereVoxels) * voxelMl, sphereMl, 0.08 * sphereMl);
  EXPECT_LE(tumourVoxels, sphereVoxels);
  EXPECT_EQ(s.coverage, 1.0);
  EXPECT_EQ(s.residualTumourMl, 0.0);
  EXPECT_DOUBLE_EQ(s.tumourAblatedMl + s.healthyAblatedMl, s.ablatedMl);
  // The zone's surface lies within one voxel (3 mm) inside the 6 mm offset of the tumour, so
  // every margin exceeds 6 − 3 mm and the smallest is at most 6 mm.
  ASSERT_TRUE(s.minMarginMm);
  EXPECT_GT(*s.minMarginMm, plannedMm - 3.0);
  EXPECT_LE(*s.minMarginMm, plannedMm + 1e-4);
  EXPECT_EQ(s.marginHistogram.atLeastMargin, 1.0);

  // The liver holds the tumour, so it reaches into the zone; it loses what the zone holds of it.
  ASSERT_TRUE(s.structures.at("liver").minDistanceMm);
  EXPECT_LT(*s.structures.at("liver").minDistanceMm, 0.0);
  EXPECT_GE(s.structures.at("liver").ablatedMl, s.tumourMl);

  // For a vessel apart from the zone, the distance between the two sets is symmetric: scoring
  // the zone against the vessel, or the vessel as a zone against the zone, agrees.
  int apart = 0;
  for (const char* name : {"aorta", "inferior_vena_cava", "portal_vein"}) {
    const StructureScore& st = s.structures.at(name);
    ASSERT_TRUE(st.minDistanceMm) << name;
    EXPECT_EQ(st.ablatedMl > 0.0, *st.minDistanceMm <= 0.0) << name;
    if (st.ablatedMl > 0.0) {
      continue;
    }
    ++apart;
    const Score swapped = scoreAblation(Mask(g, 0), critical.at(name), {{"zone", zone}});
    ASSERT_TRUE(swapped.structures.at("zone").minDistanceMm) << name;
    EXPECT_NEAR(*swapped.structures.at("zone").minDistanceMm, *st.minDistanceMm, 1e-4) << name;
    EXPECT_GE(*st.minDistanceMm, g.minSpacingMm() - 1e-4) << name;
  }
  EXPECT_GE(apart, 1);
}

}  // namespace
}  // namespace ablate
