// Patient privacy end to end: a DICOM series whose patient attributes are set goes through
// `runScenario` (with a recording); no report, log, recording, volume or image carries them.
// The one exception is ablation.seg.dcm, a DICOM SEG that must file with the CT's own series:
// it carries the CT's patient and study attributes with their values, and none the CT lacks.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include "../io/dicom_fixture.hpp"
#include "scenario.hpp"
#include "session.hpp"

namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
// The file's bytes, inflated as well when it holds a gzip stream (NRRD with gzip encoding).
std::string bytesOf(const fs::path& p) {
  std::string s = slurp(p);
  for (std::size_t at = 0; (at = s.find("\x1f\x8b", at)) != std::string::npos; at += 2) {
    z_stream z{};
    if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK) break;
    z.next_in = reinterpret_cast<Bytef*>(s.data() + at);
    z.avail_in = uInt(s.size() - at);
    std::string out(1 << 20, '\0');
    std::string all;
    int rc = Z_OK;
    while (rc == Z_OK) {
      z.next_out = reinterpret_cast<Bytef*>(out.data());
      z.avail_out = uInt(out.size());
      rc = inflate(&z, Z_NO_FLUSH);
      all.append(out.data(), out.size() - z.avail_out);
    }
    inflateEnd(&z);
    s += all;
    break;
  }
  return s;
}

// A DICOM series with every patient attribute set, and a scenario planting a tumour in it.
ablate::testing::SeriesSpec writeCase(const fs::path& dir) {
  fs::remove_all(dir);
  ablate::testing::SeriesSpec spec;
  spec.patientName = "DOE^JANE^SECRETNAME";
  spec.patientId = "PID314159265";
  spec.birthDate = "19450704";
  spec.accession = "ACC271828";
  spec.nx = 24;
  spec.ny = 24;
  spec.zMm = {0.0, 1.5, 3.0, 4.5, 6.0, 7.5, 9.0, 10.5};
  ablate::testing::writeSeries(dir / "dicom", spec);
  std::ofstream(dir / "case.json") << R"({
    "volume": {"path": "dicom"},
    "lesions": [{"name": "tumour", "centerMm": [-12.0, 18.0, 5.0], "radiiMm": [3, 3, 3], "contrastHu": -30}],
    "tissues": {"rules": [
      {"name": "air", "huRange": [-32768, -2000], "attenuationPerMm": 0, "thresholdJPerMl": 0},
      {"name": "soft", "huRange": [-1999, 32767], "attenuationPerMm": 0.3, "thresholdJPerMl": 500},
      {"name": "tumour", "label": "tumour", "attenuationPerMm": 0.3, "thresholdJPerMl": 500}]},
    "beam": {"type": "needle", "tipLengthMm": 4, "rays": 200},
    "device": {"type": "scripted", "keyframes": [{"timeS": 0, "tipMm": [-12.0, 18.0, 7.0], "direction": [0, 0, 1], "energyOn": true, "powerW": 5}]},
    "simulation": {"dtS": 1, "durationS": 3},
    "render": {"widthPx": 32, "framesAtS": [1]},
    "score": {"tumour": "tumour"}})";
  return spec;
}

}  // namespace

TEST(Privacy, RunOutputsCarryNoPatientAttributes) {
  const fs::path dir = fs::temp_directory_path() / ("ablate_privacy_" + std::to_string(::getpid()));
  const ablate::testing::SeriesSpec spec = writeCase(dir);
  std::string logs;
  ablate::app::RunOptions o;
  o.outDir = dir / "out";
  o.recordTo = dir / "out" / "session.jsonl";
  o.log = [&](const std::string& m) { logs += m + "\n"; };
  const auto r =
      ablate::app::runScenario(ablate::app::parseScenario(dir / "case.json"), std::move(o));
  logs += r.summary + r.report.dump();
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir / "out")) {
    ++files;
    const std::string bytes = bytesOf(e.path());
    const bool seg = e.path().filename() == "ablation.seg.dcm";
    for (const std::string& secret :
         {std::string("SECRETNAME"), spec.patientId, spec.birthDate, spec.accession}) {
      if (seg) {
        EXPECT_NE(bytes.find(secret), std::string::npos) << e.path() << " lacks the CT's " << secret;
      } else {
        EXPECT_EQ(bytes.find(secret), std::string::npos) << e.path() << " carries " << secret;
      }
    }
  }
  EXPECT_GE(files, 9);  // report, volumes, SEG, timeline, plot, frame, slices, recording
  EXPECT_TRUE(fs::is_regular_file(dir / "out" / "ablation.seg.dcm"));
  for (const std::string& secret :
       {std::string("SECRETNAME"), spec.patientId, spec.birthDate, spec.accession})
    EXPECT_EQ(logs.find(secret), std::string::npos) << "summary or log carries " << secret;
  fs::remove_all(dir);
}

TEST(Privacy, SegOfACtWithoutPatientAttributesCarriesNone) {
  const fs::path dir =
      fs::temp_directory_path() / ("ablate_privacy_anon_" + std::to_string(::getpid()));
  const ablate::testing::SeriesSpec spec = writeCase(dir);
  const std::vector<DcmTagKey> tags{DCM_PatientName, DCM_PatientID, DCM_PatientBirthDate,
                                    DCM_AccessionNumber};
  for (const auto& e : fs::directory_iterator(dir / "dicom")) {
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile(e.path().c_str()).good());
    for (const DcmTagKey& t : tags) ff.getDataset()->findAndDeleteElement(t);
    ASSERT_TRUE(ff.saveFile(e.path().c_str(), EXS_LittleEndianExplicit).good());
  }
  ablate::app::RunOptions o;
  o.outDir = dir / "out";
  (void)ablate::app::runScenario(ablate::app::parseScenario(dir / "case.json"), std::move(o));
  const fs::path seg = dir / "out" / "ablation.seg.dcm";
  ASSERT_TRUE(fs::is_regular_file(seg));
  DcmFileFormat ff;
  ASSERT_TRUE(ff.loadFile(seg.c_str()).good());
  for (const DcmTagKey& t : tags) {
    OFString v;
    ff.getDataset()->findAndGetOFStringArray(t, v);  // type 2: present, without a value
    EXPECT_TRUE(v.empty()) << DcmTag(t).getTagName() << " = " << v;
  }
  const std::string bytes = slurp(seg);
  for (const std::string& secret :
       {std::string("SECRETNAME"), spec.patientId, spec.birthDate, spec.accession})
    EXPECT_EQ(bytes.find(secret), std::string::npos) << seg << " carries " << secret;
  fs::remove_all(dir);
}
