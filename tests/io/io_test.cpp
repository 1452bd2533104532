// NRRD/NIfTI round trips, label resampling through world coordinates, Slicer segmentations,
// InVesalius files and broken inputs.
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>
#include <glm/gtc/matrix_transform.hpp>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "shared_data.hpp"

namespace fs = std::filesystem;
using ablate::Grid;
using ablate::InputError;
using ablate::LabelVolume;
using ablate::Volume;
using ::testing::HasSubstr;

namespace {

fs::path tmpDir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("ablate_io_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

Grid obliqueGrid() {
  Grid g;
  g.size = {7, 5, 4};
  g.spacingMm = {0.8125371, 1.3, 2.70000001};
  g.originMm = {-123.456789012, 45.6, -0.1};
  const glm::dmat4 r = glm::rotate(glm::rotate(glm::dmat4(1.0), 0.3, glm::dvec3(0, 0, 1)), -0.2,
                                   glm::dvec3(1, 0, 0));
  g.direction = glm::dmat3(r);
  return g;
}

// Geometry exactly representable in float32, as NIfTI stores it.
Grid floatExactGrid() {
  Grid g;
  g.size = {6, 5, 3};
  g.spacingMm = {0.75, 1.25, 2.5};
  g.originMm = {-100.5, 20.25, 3.0};
  g.direction = glm::dmat3(glm::dvec3(-1, 0, 0), glm::dvec3(0, -1, 0), glm::dvec3(0, 0, 1));
  return g;
}

template <class T>
Volume<T> pattern(const Grid& g, double scale, double offset) {
  Volume<T> v(g);
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] = T(offset + scale * double(i % 97));
  }
  return v;
}

std::string errorOfCt(const fs::path& p) {
  try {
    (void)ablate::io::readCt(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}
std::string errorOfLabels(const fs::path& p, const Grid& g) {
  try {
    (void)ablate::io::readLabels(p, g);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

void expectSameGeometry(const Grid& a, const Grid& b) {
  EXPECT_EQ(a.size, b.size);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a.spacingMm[i], b.spacingMm[i]) << "spacing " << i;
    EXPECT_EQ(a.originMm[i], b.originMm[i]) << "origin " << i;
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(a.direction[i][j], b.direction[i][j], 1e-15) << "direction " << i << j;
    }
  }
}

}  // namespace

TEST(WriteRead, NrrdKeepsArbitraryGeometryAndValuesExactly) {
  const Grid g = obliqueGrid();
  const auto ct = pattern<std::int16_t>(g, 41.0, -1024.0);
  const auto mask = pattern<std::uint8_t>(g, 1.0, 0.0);
  const auto energy = pattern<float>(g, 0.1234567, -3.5);
  ablate::io::writeVolume(tmpDir() / "ct.nrrd", ct);
  ablate::io::writeVolume(tmpDir() / "mask.nrrd", mask);
  ablate::io::writeVolume(tmpDir() / "energy.nrrd", energy);
  const auto ct2 = ablate::io::readCt(tmpDir() / "ct.nrrd");
  expectSameGeometry(ct2.grid(), g);
  EXPECT_TRUE(std::equal(ct.values().begin(), ct.values().end(), ct2.values().begin()));
  const auto mask2 = ablate::io::readLabels(tmpDir() / "mask.nrrd");
  expectSameGeometry(mask2.labels.grid(), g);
  EXPECT_TRUE(
      std::equal(mask.values().begin(), mask.values().end(), mask2.labels.values().begin()));
  // Float volumes come back through the label reader only as integers; check the file via
  // readCt's float path instead: rounding to HU must equal rounding the written floats.
  const auto e2 = ablate::io::readCt(tmpDir() / "energy.nrrd");
  expectSameGeometry(e2.grid(), g);
  for (std::size_t i = 0; i < energy.size(); ++i) {
    ASSERT_EQ(e2[i], std::int16_t(std::nearbyint(energy[i])));
  }
}

TEST(WriteRead, NiftiKeepsFloatExactGeometryAndValues) {
  const Grid g = floatExactGrid();
  for (const char* ext : {".nii", ".nii.gz"}) {
    const auto ct = pattern<std::int16_t>(g, 53.0, -1000.0);
    const auto mask = pattern<std::uint8_t>(g, 2.0, 1.0);
    const fs::path pc = tmpDir() / (std::string("ct") + ext);
    const fs::path pm = tmpDir() / (std::string("mask") + ext);
    ablate::io::writeVolume(pc, ct);
    ablate::io::writeVolume(pm, mask);
    ablate::io::writeVolume(tmpDir() / (std::string("energy") + ext), pattern<float>(g, 0.25, 0.0));
    const auto ct2 = ablate::io::readCt(pc);
    expectSameGeometry(ct2.grid(), g);
    EXPECT_TRUE(std::equal(ct.values().begin(), ct.values().end(), ct2.values().begin())) << ext;
    const auto m2 = ablate::io::readLabels(pm, g);  // same grid: no resampling
    EXPECT_TRUE(std::equal(mask.values().begin(), mask.values().end(), m2.labels.values().begin()))
        << ext;
  }
}

TEST(WriteRead, FloatCtIsRoundedToInt16Hu) {
  Grid g;
  g.size = {4, 1, 1};
  const Volume<float> f(g, std::vector<float>{12.4F, -3.6F, 100.5F, -1024.0F});
  ablate::io::writeVolume(tmpDir() / "float_ct.nrrd", f);
  const auto ct = ablate::io::readCt(tmpDir() / "float_ct.nrrd");
  EXPECT_EQ(ct[0], 12);
  EXPECT_EQ(ct[1], -4);
  EXPECT_EQ(ct[2], 100);  // ties to even
  EXPECT_EQ(ct[3], -1024);
}

TEST(WriteRead, BadTargetsAreInputErrors) {
  const LabelVolume v(floatExactGrid(), 1);
  EXPECT_THROW(ablate::io::writeVolume(tmpDir() / "x.png", v), InputError);
  EXPECT_THROW(ablate::io::writeVolume(tmpDir() / "no" / "such" / "dir" / "x.nrrd", v), InputError);
  // No temporary files remain after successful or failed writes.
  for (const auto& e : fs::directory_iterator(tmpDir())) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

TEST(ReadBroken, TruncatedAndCorruptedFilesNameFileAndProblem) {
  const auto ct = pattern<std::int16_t>(floatExactGrid(), 7.0, 0.0);
  for (const char* name : {"t.nrrd", "t.nii", "t.nii.gz"}) {
    const fs::path p = tmpDir() / name;
    ablate::io::writeVolume(p, ct);
    fs::resize_file(p, fs::file_size(p) * 2 / 3);
    const std::string e = errorOfCt(p);
    EXPECT_THAT(e, HasSubstr(p.string())) << name;
    EXPECT_THAT(e, HasSubstr("cannot read")) << name << ": " << e;
  }
  const fs::path junk = tmpDir() / "junk.nrrd";
  std::ofstream(junk) << "this is not an image\n";
  EXPECT_THAT(errorOfCt(junk), HasSubstr(junk.string()));
  EXPECT_THAT(errorOfCt(tmpDir() / "absent.nii.gz"), HasSubstr("not found"));
  std::ofstream(tmpDir() / "x.jpg") << "jpeg";
  EXPECT_THAT(errorOfCt(tmpDir() / "x.jpg"), HasSubstr("unknown image format"));
}

TEST(ReadFormats, MetaImageAndDetachedNrrdHeaders) {
  // Raw int16 little-endian voxels 0..11, shared by both headers.
  std::string raw;
  for (int v = 0; v < 12; ++v) {
    const auto u = std::uint16_t(std::int16_t(v * 10 - 50));
    raw.push_back(char(u & 0xFF));
    raw.push_back(char(u >> 8));
  }
  std::ofstream(tmpDir() / "vox.raw", std::ios::binary) << raw;
  std::ofstream(tmpDir() / "m.mhd")
      << "ObjectType = Image\nNDims = 3\nDimSize = 3 2 2\n"
         "ElementSpacing = 0.5 0.25 2\nOffset = 1 2 3\n"
         "TransformMatrix = 1 0 0 0 1 0 0 0 1\nElementType = MET_SHORT\n"
         "ElementByteOrderMSB = False\nElementDataFile = vox.raw\n";
  std::ofstream(tmpDir() / "n.nhdr")
      << "NRRD0004\ntype: short\ndimension: 3\nspace: left-posterior-superior\n"
         "sizes: 3 2 2\nspace directions: (0.5,0,0) (0,0.25,0) (0,0,2)\n"
         "kinds: domain domain domain\nendian: little\nencoding: raw\n"
         "space origin: (1,2,3)\ndata file: vox.raw\n";
  for (const char* name : {"m.mhd", "n.nhdr"}) {
    const auto ct = ablate::io::readCt(tmpDir() / name);
    EXPECT_EQ(ct.grid().size, glm::ivec3(3, 2, 2)) << name;
    EXPECT_EQ(ct.grid().spacingMm, glm::dvec3(0.5, 0.25, 2.0)) << name;
    EXPECT_EQ(ct.grid().originMm, glm::dvec3(1.0, 2.0, 3.0)) << name;
    for (int v = 0; v < 12; ++v) {
      EXPECT_EQ(ct[std::size_t(v)], v * 10 - 50) << name;
    }
  }
  fs::resize_file(tmpDir() / "vox.raw", 10);
  EXPECT_THAT(errorOfCt(tmpDir() / "m.mhd"), HasSubstr("cannot read"));
  EXPECT_THAT(errorOfCt(tmpDir() / "n.nhdr"), HasSubstr("cannot read"));
}

TEST(Resample, CoarserGridFollowsNearestNeighbourInWorld) {
  Grid ct;
  ct.size = {20, 6, 6};
  ct.spacingMm = glm::dvec3(1.0);
  Grid lab;
  lab.size = {10, 3, 3};
  lab.spacingMm = glm::dvec3(2.0);
  lab.originMm = {0.25, 0.25, 0.25};  // no CT centre falls on a tie
  LabelVolume src(lab);
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 3; ++j) {
      for (int i = 0; i < 10; ++i) {
        src.at(i, j, k) = std::uint8_t(1 + i + 10 * j);
      }
    }
  }
  const LabelVolume out = ablate::io::resampleNearest(src, ct, "test");
  for (int k = 0; k < 6; ++k) {
    for (int j = 0; j < 6; ++j) {
      for (int i = 0; i < 20; ++i) {
        const int si = int(std::floor((double(i) - 0.25) / 2.0 + 0.5));
        const int sj = int(std::floor((double(j) - 0.25) / 2.0 + 0.5));
        const int sk = int(std::floor((double(k) - 0.25) / 2.0 + 0.5));
        const bool in = si >= 0 && si < 10 && sj >= 0 && sj < 3 && sk >= 0 && sk < 3;
        ASSERT_EQ(out.at(i, j, k), in ? 1 + si + 10 * sj : 0) << i << "," << j << "," << k;
      }
    }
  }
}

TEST(Resample, KnownShiftMovesLabelsByExactlyThatShift) {
  Grid ct;
  ct.size = {12, 12, 12};
  ct.spacingMm = {1.5, 1.5, 1.5};
  ct.originMm = {10.0, -5.0, 2.0};
  Grid lab = ct;
  lab.originMm += glm::dvec3(0.0, 3 * 1.5, -2 * 1.5);  // +3 voxels in y, -2 in z
  LabelVolume src(lab);
  for (int k = 4; k < 7; ++k) {
    for (int j = 2; j < 5; ++j) {
      for (int i = 1; i < 9; ++i) {
        src.at(i, j, k) = 9;
      }
    }
  }
  const auto out = ablate::io::resampleNearest(src, ct, "test");
  for (int k = 0; k < 12; ++k) {
    for (int j = 0; j < 12; ++j) {
      for (int i = 0; i < 12; ++i) {
        const bool in = i >= 1 && i < 9 && j >= 5 && j < 8 && k >= 2 && k < 5;
        ASSERT_EQ(out.at(i, j, k), in ? 9 : 0) << i << "," << j << "," << k;
      }
    }
  }
}

TEST(Resample, RotatedLabelGridMapsThroughWorldCoordinates) {
  Grid ct;
  ct.size = {10, 10, 4};
  ct.originMm = {-4.5, -4.5, 0.0};
  Grid lab = ct;
  // Index axes rotated 90° about z: i runs along world +y, j along world -x.
  lab.direction = glm::dmat3(glm::dvec3(0, 1, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 0, 1));
  lab.originMm = {4.5, -4.5, 0.0};
  LabelVolume src(lab);
  for (int k = 0; k < 4; ++k) {
    for (int j = 0; j < 10; ++j) {
      for (int i = 0; i < 10; ++i) {
        const glm::dvec3 w = lab.indexToWorld(glm::dvec3(i, j, k));
        src.at(i, j, k) = std::uint8_t(w.x > 1.0 && w.y < -2.0 ? 3 : 0);
      }
    }
  }
  const auto out = ablate::io::resampleNearest(src, ct, "test");
  std::size_t n = 0;
  for (int k = 0; k < 4; ++k) {
    for (int j = 0; j < 10; ++j) {
      for (int i = 0; i < 10; ++i) {
        const glm::dvec3 w = ct.indexToWorld(glm::dvec3(i, j, k));
        ASSERT_EQ(out.at(i, j, k), w.x > 1.0 && w.y < -2.0 ? 3 : 0) << i << "," << j << "," << k;
        n += out.at(i, j, k) == 3;
      }
    }
  }
  EXPECT_EQ(n, std::size_t(4 * 3 * 4));
}

TEST(Resample, DisjointGridsAreAnInputErrorWhenReadFromFile) {
  Grid lab = floatExactGrid();
  ablate::io::writeVolume(tmpDir() / "far.nrrd", LabelVolume(lab, 1));
  Grid ct = lab;
  ct.originMm.z += 1000.0;
  const std::string e = errorOfLabels(tmpDir() / "far.nrrd", ct);
  EXPECT_THAT(e, HasSubstr((tmpDir() / "far.nrrd").string()));
  EXPECT_THAT(e, HasSubstr("does not overlap"));
}

TEST(Labels, ValuesOutsideUint8AreRejected) {
  const Grid g = floatExactGrid();
  Volume<std::int16_t> v(g, 0);
  v[3] = 300;
  ablate::io::writeVolume(tmpDir() / "big.nrrd", v);
  EXPECT_THAT(errorOfLabels(tmpDir() / "big.nrrd", g), HasSubstr("not an integer in 0..255"));
}

namespace {
// A Slicer-style .seg.nrrd written by hand: `layers` > 1 adds a leading list axis.
void writeSegNrrd(const fs::path& p, int layers, const std::string& segments,
                  const std::vector<std::uint8_t>& data) {
  std::ofstream f(p, std::ios::binary);
  f << "NRRD0004\ntype: unsigned char\n";
  if (layers == 1) {
    f << "dimension: 3\nspace: left-posterior-superior\nsizes: 3 2 2\n"
         "space directions: (2,0,0) (0,2,0) (0,0,3)\nkinds: domain domain domain\n";
  } else {
    f << "dimension: 4\nspace: left-posterior-superior\nsizes: " << layers
      << " 3 2 2\n"
         "space directions: none (2,0,0) (0,2,0) (0,0,3)\nkinds: list domain domain domain\n";
  }
  f << "encoding: raw\nspace origin: (10,20,30)\n" << segments << "\n";
  f.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
}
}  // namespace

TEST(Labels, SlicerSegmentationGivesNamesAndValues) {
  const fs::path p = tmpDir() / "one.seg.nrrd";
  writeSegNrrd(
      p, 1,
      "Segment0_ID:=Segment_1\nSegment0_Name:=liver\nSegment0_LabelValue:=1\nSegment0_Layer:=0\n"
      "Segment1_ID:=Segment_2\nSegment1_Name:=tumour\nSegment1_LabelValue:=3\nSegment1_Layer:=0\n",
      {0, 1, 1, 3, 1, 0, 0, 0, 3, 3, 1, 1});
  const auto m = ablate::io::readLabels(p);
  EXPECT_EQ(m.names, (std::map<int, std::string>{{1, "liver"}, {3, "tumour"}}));
  EXPECT_EQ(m.labels.grid().originMm, glm::dvec3(10, 20, 30));
  EXPECT_EQ(m.labels.grid().spacingMm, glm::dvec3(2, 2, 3));
  const std::vector<std::uint8_t> want{0, 1, 1, 3, 1, 0, 0, 0, 3, 3, 1, 1};
  EXPECT_TRUE(std::equal(want.begin(), want.end(), m.labels.values().begin()));
}

TEST(Labels, SlicerLayersAreFlattenedWithUniqueValues) {
  const fs::path p = tmpDir() / "two.seg.nrrd";
  // Interleaved (layer fastest): layer 0 = liver (1), layer 1 = vessel (1), overlapping in voxel 2.
  const std::vector<std::uint8_t> data{1, 0, 1, 0, 1, 1, 0, 1, 0, 0, 0, 0,
                                       0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1};
  writeSegNrrd(p, 2,
               "Segment0_Name:=liver\nSegment0_LabelValue:=1\nSegment0_Layer:=0\n"
               "Segment1_Name:=vessel\nSegment1_LabelValue:=1\nSegment1_Layer:=1\n",
               data);
  const auto m = ablate::io::readLabels(p);
  EXPECT_EQ(m.names, (std::map<int, std::string>{{1, "liver"}, {2, "vessel"}}));
  const std::vector<std::uint8_t> want{1, 1, 2, 2, 0, 0, 0, 0, 0, 0, 1, 2};
  ASSERT_EQ(m.labels.size(), want.size());
  EXPECT_TRUE(std::equal(want.begin(), want.end(), m.labels.values().begin()));
}

// ---- InVesalius ----------------------------------------------------------------------------
namespace {
void tarMember(std::string& tar, const std::string& name, const std::string& data) {
  std::array<char, 512> h{};
  std::memcpy(h.data(), name.data(), name.size());
  std::snprintf(h.data() + 100, 8, "%07o", 0644);
  std::snprintf(h.data() + 108, 8, "%07o", 0);
  std::snprintf(h.data() + 116, 8, "%07o", 0);
  std::snprintf(h.data() + 124, 12, "%011zo", data.size());
  std::snprintf(h.data() + 136, 12, "%011o", 0);
  h[156] = '0';
  std::memcpy(h.data() + 257, "ustar", 6);
  std::memcpy(h.data() + 263, "00", 2);
  std::memset(h.data() + 148, ' ', 8);
  unsigned sum = 0;
  for (char c : h) {
    sum += unsigned(static_cast<unsigned char>(c));
  }
  std::snprintf(h.data() + 148, 8, "%06o", sum);
  tar.append(h.data(), h.size());
  tar += data;
  tar.append((512 - data.size() % 512) % 512, '\0');
}

void writeInv3(const fs::path& p, const std::string& plist, const std::string& matrix) {
  std::string tar;
  tarMember(tar, "tmpx/main.plist", plist);
  tarMember(tar, "tmpx/matrix.dat", matrix);
  tar.append(1024, '\0');
  gzFile f = gzopen(p.string().c_str(), "wb");
  gzwrite(f, tar.data(), unsigned(tar.size()));
  gzclose(f);
}

const char* kPlist = R"(<?xml version="1.0" encoding="UTF-8"?>
<plist version="1.0">
<dict>
	<key>matrix</key>
	<dict>
		<key>dtype</key><string>int16</string>
		<key>filename</key><string>matrix.dat</string>
		<key>shape</key><array><integer>2</integer><integer>3</integer><integer>4</integer></array>
	</dict>
	<key>modality</key><string>CT</string>
	<key>name</key><string>SECRET PATIENT</string>
	<key>spacing</key><array><real>0.5</real><real>0.75</real><real>1.5</real></array>
	<key>masks</key><dict></dict>
</dict>
</plist>
)";
}  // namespace

TEST(Inv3, ReadsSyntheticProject) {
  std::string raw;
  for (int v = 0; v < 24; ++v) {
    const auto u = std::uint16_t(std::int16_t(-1000 + 100 * v));
    raw.push_back(char(u & 0xFF));
    raw.push_back(char(u >> 8));
  }
  const fs::path p = tmpDir() / "small.inv3";
  writeInv3(p, kPlist, raw);
  const auto ct = ablate::io::readCt(p);
  EXPECT_EQ(ct.grid().size, glm::ivec3(4, 3, 2));  // shape is (z, y, x)
  EXPECT_EQ(ct.grid().spacingMm, glm::dvec3(0.5, 0.75, 1.5));
  for (int v = 0; v < 24; ++v) {
    EXPECT_EQ(ct[std::size_t(v)], -1000 + 100 * v);
  }
  EXPECT_EQ(ct.at(3, 0, 0), -700);  // x fastest

  writeInv3(tmpDir() / "short.inv3", kPlist, raw.substr(0, 40));
  EXPECT_THAT(errorOfCt(tmpDir() / "short.inv3"),
              HasSubstr("matrix.dat holds 40 bytes; expected 48"));
  const fs::path cut = tmpDir() / "cut.inv3";
  fs::copy_file(p, cut, fs::copy_options::overwrite_existing);
  fs::resize_file(cut, fs::file_size(cut) / 2);
  EXPECT_THAT(errorOfCt(cut), HasSubstr("truncated or corrupted"));
}

// The head CT that cmake/setup-debian.sh fetches into data/ (not shared data; skipped when absent).
TEST(Inv3, ReadsDebianCraniumWhenFetched) {
  const fs::path p = fs::path(ABLATE_SOURCE_DIR) / "data" / "Cranium.inv3";
  if (!fs::exists(p)) {
    // CI runs the setup script, so there the file must be there.
    if (ablate::testing::sharedDataRequired()) {
      FAIL() << p << " absent although .ci/run ran cmake/setup-debian.sh";
    }
    GTEST_SKIP() << p << " absent: run cmake/setup-debian.sh";
  }
  const auto ct = ablate::io::readCt(p);
  EXPECT_EQ(ct.grid().size, glm::ivec3(256, 256, 108));
  EXPECT_NEAR(ct.grid().spacingMm.x, 0.957, 1e-3);
  EXPECT_NEAR(ct.grid().spacingMm.z, 1.5, 1e-12);
  const auto [lo, hi] = std::minmax_element(ct.values().begin(), ct.values().end());
  EXPECT_EQ(*lo, -1024);
  EXPECT_GT(*hi, 2000);  // skull
  EXPECT_LE(*hi, 3033);  // main.plist's scalar_range
}
