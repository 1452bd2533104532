// The DICOM SEG of ../shared/data/ct/dcmqi-liver-3slice (dcmqi's liver on its three CT slices)
// read onto that CT: the segment's name, and its voxels against two independent counts: the
// set bits of the file's raw PixelData (DCMTK directly, no dcmseg) and dcmqi's NRRD of the same
// segmentation, voxel for voxel.
#include <algorithm>
#include <cstdint>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <gtest/gtest.h>

#include "ablate/io.hpp"
#include "shared_data.hpp"

using ablate::testing::sharedPath;

namespace {
constexpr const char* kDir = "data/ct/dcmqi-liver-3slice";

// Set bits of the first `bits` bits of the file's PixelData (binary SEG: one bit a voxel).
std::size_t rawSetBits(const std::string& file, std::size_t bits) {
  DcmFileFormat ff;
  EXPECT_TRUE(ff.loadFile(file.c_str()).good());
  const Uint8* data = nullptr;
  unsigned long n = 0;
  EXPECT_TRUE(ff.getDataset()->findAndGetUint8Array(DCM_PixelData, data, &n).good());
  EXPECT_GE(n * 8, bits);
  std::size_t set = 0;
  for (std::size_t b = 0; b < bits; ++b) set += (data[b / 8] >> (b % 8)) & 1U;
  return set;
}
}  // namespace

TEST(SharedSeg, DcmqiLiverSegReadsOntoItsCtWithTheFileOwnBitCount) {
  ABLATE_REQUIRE_SHARED(kDir);
  const std::string dir = sharedPath(kDir).string();
  const auto ct = ablate::io::readCt(dir + "/ct-3slice");
  ablate::io::LabelReadOptions ro;
  ro.frameOfReferenceUid = ablate::io::ctFrameOfReference(dir + "/ct-3slice");
  EXPECT_EQ(ro.frameOfReferenceUid, "1.2.392.200103.20080913.113635.3.2009.6.22.21.44.34.23882.1");
  const auto seg = ablate::io::readLabels(dir + "/liver.dcm", ct.grid(), ro);
  ASSERT_EQ(seg.names.size(), 1U);
  EXPECT_EQ(seg.names.at(1), "Liver");
  std::size_t liver = 0;
  for (std::size_t i = 0; i < seg.labels.size(); ++i) liver += seg.labels[i] == 1 ? 1 : 0;
  EXPECT_EQ(liver, rawSetBits(dir + "/liver.dcm", std::size_t(3) * 512 * 512));
  EXPECT_EQ(liver, 107098U);  // 36233 + 35645 + 35220 on the three frames
  // dcmqi's NRRD export of the same segmentation, on the same grid: voxel for voxel.
  const auto nrrd = ablate::io::readLabels(dir + "/liver_seg.nrrd", ct.grid());
  for (std::size_t i = 0; i < seg.labels.size(); ++i)
    ASSERT_EQ(seg.labels[i] != 0, nrrd.labels[i] != 0) << "voxel " << i;
  // The folder holding it reads the same (its one SEG file; the CT subfolder is skipped).
  const auto viaFolder = ablate::io::readLabels(dir, ct.grid(), ro);
  EXPECT_TRUE(viaFolder.labels.values().size() == seg.labels.values().size() &&
              std::equal(viaFolder.labels.values().begin(), viaFolder.labels.values().end(),
                         seg.labels.values().begin()));
}

TEST(SharedSeg, DcmqiLiverSegOnAnotherSeriesFrameOfReferenceIsRefused) {
  ABLATE_REQUIRE_SHARED(kDir);
  const std::string dir = sharedPath(kDir).string();
  const auto ct = ablate::io::readCt(dir + "/ct-3slice");
  ablate::io::LabelReadOptions ro;
  ro.frameOfReferenceUid = "1.2.826.0.1.3680043.9.7777.2";
  try {
    (void)ablate::io::readLabels(dir + "/liver.dcm", ct.grid(), ro);
    FAIL() << "no error";
  } catch (const ablate::InputError& e) {
    EXPECT_EQ(e.where(), dir + "/liver.dcm");
    EXPECT_NE(std::string(e.what()).find("FrameOfReferenceUID"), std::string::npos) << e.what();
  }
}
