// DICOM series reading on synthetic series written by the test (tests/io/dicom_fixture.hpp).
#include <fstream>
#include <iterator>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "dicom_fixture.hpp"

namespace fs = std::filesystem;
using ablate::InputError;
using ablate::testing::fixtureHu;
using ablate::testing::SeriesSpec;
using ablate::testing::writeSeries;
using ::testing::HasSubstr;

namespace {

fs::path freshDir(const std::string& name) {
  fs::path d =
      fs::temp_directory_path() / ("ablate_dicom_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Whole file, gunzipped when it is gzip (gzread passes other files through unchanged).
std::string slurpInflated(const fs::path& p) {
  gzFile f = gzopen(p.string().c_str(), "rb");
  std::string out;
  if (f == nullptr) {
    return out;
  }
  char buf[65536];
  int n = 0;
  while ((n = gzread(f, buf, sizeof buf)) > 0) {
    out.append(buf, std::size_t(n));
  }
  gzclose(f);
  return out;
}

std::string errorOf(const fs::path& p, const ablate::io::CtReadOptions& opt = {}) {
  try {
    (void)ablate::io::readCt(p, opt);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

void expectFixture(const ablate::HuVolume& ct, const SeriesSpec& s) {
  ASSERT_EQ(ct.grid().size, glm::ivec3(s.nx, s.ny, int(s.zMm.size())));
  EXPECT_DOUBLE_EQ(ct.grid().spacingMm.x, s.pixelMm);
  EXPECT_DOUBLE_EQ(ct.grid().spacingMm.y, s.pixelMm);
  EXPECT_NEAR(ct.grid().spacingMm.z, s.zMm[1] - s.zMm[0], 1e-9);
  EXPECT_EQ(ct.grid().originMm, glm::dvec3(s.originXMm, s.originYMm, s.zMm.front()));
  EXPECT_EQ(ct.grid().direction, glm::dmat3(1.0));
  for (int k = 0; k < ct.grid().size.z; ++k) {
    for (int j = 0; j < s.ny; ++j) {
      for (int i = 0; i < s.nx; ++i) {
        ASSERT_EQ(ct.at(i, j, k), fixtureHu(i, j, k)) << i << "," << j << "," << k;
      }
    }
  }
}

}  // namespace

TEST(Dicom, ReadsSeriesSortedByPositionWithExactGeometry) {
  const fs::path d = freshDir("plain");
  SeriesSpec s;
  writeSeries(d, s);
  expectFixture(ablate::io::readCt(d), s);
  fs::remove_all(d);
}

TEST(Dicom, DecodesJpeg2000CompressedSlices) {
  const fs::path d = freshDir("j2k");
  SeriesSpec s;
  s.compress = true;
  writeSeries(d, s);
  // The files really carry a JPEG 2000 transfer syntax (1.2.840.10008.1.2.4.90/.91).
  bool compressed = false;
  for (const auto& e : fs::directory_iterator(d)) {
    compressed = compressed || slurp(e.path()).find("1.2.840.10008.1.2.4.9") != std::string::npos;
  }
  EXPECT_TRUE(compressed);
  expectFixture(ablate::io::readCt(d), s);
  fs::remove_all(d);
}

TEST(Dicom, TwoSeriesFailListingThemOrPickByUid) {
  const fs::path d = freshDir("two");
  SeriesSpec a;
  SeriesSpec b;
  b.seriesUid = "1.2.826.0.1.3680043.9.7777.2";
  b.filePrefix = "other";
  b.zMm = {100.0, 101.0, 102.0};
  writeSeries(d, a);
  writeSeries(d, b);
  const std::string e = errorOf(d);
  EXPECT_THAT(e, HasSubstr(d.string()));
  EXPECT_THAT(e, HasSubstr("2 DICOM series"));
  EXPECT_THAT(e, HasSubstr(a.seriesUid));
  EXPECT_THAT(e, HasSubstr(b.seriesUid));
  ablate::io::CtReadOptions opt;
  opt.seriesUid = b.seriesUid;
  const auto ct = ablate::io::readCt(d, opt);
  EXPECT_EQ(ct.grid().size.z, 3);
  EXPECT_DOUBLE_EQ(ct.grid().originMm.z, 100.0);
  opt.seriesUid = "1.2.3";
  EXPECT_THAT(errorOf(d, opt), HasSubstr("no series with SeriesInstanceUID 1.2.3"));
  fs::remove_all(d);
}

TEST(Dicom, MissingSliceIsOneClearError) {
  const fs::path d = freshDir("missing");
  SeriesSpec s;
  s.zMm = {0.0, 2.5, 7.5, 10.0};
  writeSeries(d, s);
  const std::string e = errorOf(d);
  EXPECT_THAT(e, HasSubstr(d.string()));
  EXPECT_THAT(e, HasSubstr("missing slice"));
  EXPECT_THAT(e, HasSubstr("gap of 5 mm"));
  fs::remove_all(d);
}

TEST(Dicom, UnevenSpacingIsOneClearError) {
  const fs::path d = freshDir("uneven");
  SeriesSpec s;
  s.zMm = {0.0, 2.5, 5.5, 7.5, 10.0};
  writeSeries(d, s);
  const std::string e = errorOf(d);
  EXPECT_THAT(e, HasSubstr(d.string()));
  EXPECT_THAT(e, HasSubstr("uneven slice spacing"));
  fs::remove_all(d);
}

TEST(Dicom, NonCtModalityIsRejected) {
  const fs::path d = freshDir("mr");
  SeriesSpec s;
  s.modality = "MR";
  writeSeries(d, s);
  const std::string e = errorOf(d);
  EXPECT_THAT(e, HasSubstr("modality is \"MR\"; expected CT"));
  EXPECT_THAT(e, HasSubstr(d.string()));
  fs::remove_all(d);
}

TEST(Dicom, TiltedStackIsRejected) {
  const fs::path d = freshDir("tilt");
  SeriesSpec s;
  writeSeries(d, s);
  SeriesSpec shifted = s;  // one more slice, displaced sideways as a gantry tilt would
  shifted.zMm = {10.0};
  shifted.originXMm += 3.0;
  shifted.filePrefix = "tilted";
  writeSeries(d, shifted);
  EXPECT_THAT(errorOf(d), HasSubstr("not stacked along the slice normal"));
  fs::remove_all(d);
}

TEST(Dicom, TruncatedSliceIsAnInputError) {
  const fs::path d = freshDir("trunc");
  SeriesSpec s;
  writeSeries(d, s);
  const fs::path victim = d / "slice99.dcm";  // the second slice by position
  ASSERT_TRUE(fs::exists(victim));
  fs::resize_file(victim, fs::file_size(victim) / 2);
  const std::string e = errorOf(d);
  // The reader names the truncated file itself and says what is wrong with it.
  EXPECT_THAT(e, HasSubstr(victim.string() + ":"));
  EXPECT_THAT(e, HasSubstr("truncated"));
  fs::remove_all(d);
}

TEST(Dicom, FolderWithoutDicomIsAnInputError) {
  const fs::path d = freshDir("empty");
  std::ofstream(d / "notes.txt") << "not dicom";
  EXPECT_THAT(errorOf(d), HasSubstr(d.string() + ": folder holds no DICOM image slices"));
  fs::remove_all(d);
}

// Patient privacy: nothing written after loading a series carries its patient attributes.
TEST(Dicom, WrittenImagesAndErrorsCarryNoPatientAttributes) {
  const fs::path d = freshDir("privacy");
  SeriesSpec s;
  s.patientName = "DOE^JANE^SECRETNAME";
  s.patientId = "PID314159265";
  s.birthDate = "19450704";
  s.accession = "ACC271828";
  writeSeries(d / "dicom", s);
  ASSERT_THAT(slurp(d / "dicom" / "slice100.dcm"),
              HasSubstr("SECRETNAME"));  // the fixture has them
  const auto ct = ablate::io::readCt(d / "dicom");
  ablate::Volume<float> energy(ct.grid(), 1.5F);
  ablate::LabelVolume mask(ct.grid(), 1);
  const fs::path out = d / "out";
  fs::create_directories(out);
  ablate::io::writeVolume(out / "ct.nrrd", ct);
  ablate::io::writeVolume(out / "ct.nii.gz", ct);
  ablate::io::writeVolume(out / "mask.nrrd", mask);
  ablate::io::writeVolume(out / "mask.nii", mask);
  ablate::io::writeVolume(out / "energy.nii.gz", energy);
  // Error messages a user may log: a two-series listing and a bad UID.
  SeriesSpec other = s;
  other.seriesUid = "1.2.826.0.1.3680043.9.7777.9";
  other.filePrefix = "b";
  writeSeries(d / "dicom", other);
  std::string logs = errorOf(d / "dicom");
  ablate::io::CtReadOptions opt;
  opt.seriesUid = "9.9";
  logs += errorOf(d / "dicom", opt);
  int files = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    ++files;
    const std::string bytes = slurpInflated(e.path());
    for (const std::string& secret :
         {s.patientName, std::string("SECRETNAME"), s.patientId, s.birthDate, s.accession}) {
      EXPECT_EQ(bytes.find(secret), std::string::npos) << e.path() << " carries " << secret;
    }
  }
  EXPECT_EQ(files, 5);  // and no temporary files were left behind
  for (const std::string& secret :
       {std::string("SECRETNAME"), s.patientId, s.birthDate, s.accession}) {
    EXPECT_EQ(logs.find(secret), std::string::npos) << "error text carries " << secret;
  }
  fs::remove_all(d);
}
