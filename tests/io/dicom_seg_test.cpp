// DICOM SEG out and in on synthetic CT series (written by the test with ITK/GDCM): the round
// trip voxel for voxel, sparse frames, the overlap rule, the references and patient attributes
// the SEG carries, and the errors for a foreign Frame of Reference, a geometry mismatch and a
// truncated file. DCMTK is used here directly only to inspect and alter the written files.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcsequen.h>
#include <gtest/gtest.h>

#include "ablate/io.hpp"
#include "dicom_fixture.hpp"
#include "error_of.hpp"

namespace fs = std::filesystem;
using ablate::testing::errorOf;
using ablate::LabelVolume;

namespace {

fs::path tmpDir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("ablate_seg_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

ablate::testing::SeriesSpec oddSpec() {
  ablate::testing::SeriesSpec spec;
  spec.nx = 15;  // 165 voxels a slice: frames do not end on a byte
  spec.ny = 11;
  spec.zMm = {0.0, 2.0, 4.0, 6.0, 8.0, 10.0};
  return spec;
}

// A sphere of radius r voxels about (ci, cj, ck), in voxel units.
LabelVolume sphere(const ablate::Grid& g, double ci, double cj, double ck, double r) {
  LabelVolume m(g, std::uint8_t{0});
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        const double d2 = (i - ci) * (i - ci) + (j - cj) * (j - cj) + (k - ck) * (k - ck);
        m.at(i, j, k) = std::uint8_t(d2 <= r * r ? 1 : 0);
      }
  return m;
}

std::string attribute(const fs::path& file, const DcmTagKey& tag, bool* present = nullptr) {
  DcmFileFormat ff;
  EXPECT_TRUE(ff.loadFile(file.c_str()).good()) << file;
  OFString v;
  const bool found = ff.getDataset()->findAndGetOFStringArray(tag, v).good();
  if (present != nullptr) *present = found;
  return found ? std::string(v.c_str()) : std::string();
}

void setAttribute(const fs::path& file, const DcmTagKey& tag, const char* value) {
  DcmFileFormat ff;
  ASSERT_TRUE(ff.loadFile(file.c_str()).good());
  ASSERT_TRUE(ff.getDataset()->putAndInsertString(tag, value).good());
  ASSERT_TRUE(ff.saveFile(file.c_str(), EXS_LittleEndianExplicit).good());
}

struct Case {
  fs::path ct;
  ablate::HuVolume hu;
  std::string forUid;
  LabelVolume zone, tumour;
};

Case makeCase(const std::string& name, const ablate::testing::SeriesSpec& spec = oddSpec()) {
  Case c;
  c.ct = tmpDir() / name;
  ablate::testing::writeSeries(c.ct, spec);
  c.hu = ablate::io::readCt(c.ct);
  c.forUid = ablate::io::ctFrameOfReference(c.ct);
  // The zone spans slices 1..3 only (sparse frames); the tumour sits inside it.
  c.zone = sphere(c.hu.grid(), 7.0, 5.0, 2.0, 1.6);
  c.tumour = sphere(c.hu.grid(), 7.0, 5.0, 2.0, 0.9);
  return c;
}

fs::path writeSeg(const Case& c, const std::string& name) {
  fs::path out = tmpDir() / name;
  ablate::io::writeDicomSeg(out, c.ct, {},
                            {{"ablation zone", ablate::io::SegmentKind::AblationZone, &c.zone},
                             {"tumour", ablate::io::SegmentKind::Tumour, &c.tumour}});
  return out;
}

}  // namespace

TEST(DicomSeg, ZoneAndTumourRoundTripVoxelForVoxel) {
  const Case c = makeCase("ct_rt");
  EXPECT_EQ(c.forUid, oddSpec().frameOfReferenceUid);
  const fs::path seg = writeSeg(c, "rt.seg.dcm");
  ablate::io::LabelReadOptions ro;
  ro.frameOfReferenceUid = c.forUid;
  const LabelVolume zone = ablate::io::readDicomSegment(seg, c.hu.grid(), 1, ro);
  const LabelVolume tumour = ablate::io::readDicomSegment(seg, c.hu.grid(), 2, ro);
  std::size_t inZone = 0, inTumour = 0;
  for (std::size_t v = 0; v < zone.size(); ++v) {
    ASSERT_EQ(zone[v], c.zone[v]) << "zone voxel " << v;
    ASSERT_EQ(tumour[v], c.tumour[v]) << "tumour voxel " << v;
    inZone += zone[v];
    inTumour += tumour[v];
  }
  EXPECT_EQ(inZone, 19U);  // the r = 1.6 voxel ball: 1 + 6 + 12 lattice points
  EXPECT_EQ(inTumour, 1U);
  // Overlap rule: in the flattened label map the higher SegmentNumber (the tumour) wins.
  const auto m = ablate::io::readLabels(seg, c.hu.grid(), ro);
  ASSERT_EQ(m.names.size(), 2U);
  EXPECT_EQ(m.names.at(1), "ablation zone");
  EXPECT_EQ(m.names.at(2), "tumour");
  for (std::size_t v = 0; v < zone.size(); ++v) {
    const int expect = c.tumour[v] != 0 ? 2 : (c.zone[v] != 0 ? 1 : 0);
    ASSERT_EQ(int(m.labels[v]), expect) << "voxel " << v;
  }
}

TEST(DicomSeg, FramesAreSparseAndReferenceTheSeries) {
  const Case c = makeCase("ct_refs");
  const fs::path seg = writeSeg(c, "refs.seg.dcm");
  // The zone (radius 1.6 voxels about slice 2) has voxels on slices 1..3, the tumour (0.9) on
  // slice 2 only: 3 + 1 frames of the 2 x 6 a dense SEG would hold.
  EXPECT_EQ(attribute(seg, DCM_NumberOfFrames), "4");
  EXPECT_EQ(attribute(seg, DCM_FrameOfReferenceUID), c.forUid);
  EXPECT_EQ(attribute(seg, DCM_StudyInstanceUID), "1.2.826.0.1.3680043.9.7777.0");
  EXPECT_EQ(attribute(seg, DCM_Modality), "SEG");
  DcmFileFormat ff;
  ASSERT_TRUE(ff.loadFile(seg.c_str()).good());
  DcmItem* series = nullptr;
  ASSERT_TRUE(ff.getDataset()->findAndGetSequenceItem(DCM_ReferencedSeriesSequence, series, 0).good());
  OFString uid;
  ASSERT_TRUE(series->findAndGetOFString(DCM_SeriesInstanceUID, uid).good());
  EXPECT_EQ(std::string(uid.c_str()), oddSpec().seriesUid);
  DcmSequenceOfItems* instances = nullptr;
  ASSERT_TRUE(series->findAndGetSequence(DCM_ReferencedInstanceSequence, instances).good());
  EXPECT_EQ(instances->card(), oddSpec().zMm.size());
  // The patient attributes the CT has, copied with their values.
  EXPECT_EQ(attribute(seg, DCM_PatientName), oddSpec().patientName);
  EXPECT_EQ(attribute(seg, DCM_PatientID), oddSpec().patientId);
}

TEST(DicomSeg, CarriesNoPatientAttributeTheCtLacks) {
  Case c = makeCase("ct_anon");
  for (const auto& e : fs::directory_iterator(c.ct)) {
    DcmFileFormat ff;
    ASSERT_TRUE(ff.loadFile(e.path().c_str()).good());
    for (const DcmTagKey& t : {DCM_PatientName, DCM_PatientID, DCM_PatientBirthDate, DCM_AccessionNumber})
      ff.getDataset()->findAndDeleteElement(t);
    ASSERT_TRUE(ff.saveFile(e.path().c_str(), EXS_LittleEndianExplicit).good());
  }
  const fs::path seg = writeSeg(c, "anon.seg.dcm");
  // Patient Name and ID are type 2 in a SEG: present, without a value.
  for (const DcmTagKey& t : {DCM_PatientName, DCM_PatientID, DCM_PatientBirthDate, DCM_AccessionNumber})
    EXPECT_EQ(attribute(seg, t), "") << DcmTag(t).getTagName();
  std::ifstream in(seg, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), {}};
  for (const std::string& secret : {oddSpec().patientName, oddSpec().patientId, oddSpec().birthDate})
    EXPECT_EQ(bytes.find(secret), std::string::npos) << secret;
}

TEST(DicomSeg, ForeignFrameOfReferenceIsOneErrorNamingTheFile) {
  const Case c = makeCase("ct_for");
  const fs::path seg = writeSeg(c, "for.seg.dcm");
  setAttribute(seg, DCM_FrameOfReferenceUID, "1.2.3.4.5");
  ablate::io::LabelReadOptions ro;
  ro.frameOfReferenceUid = c.forUid;
  const std::string e = errorOf([&] { (void)ablate::io::readLabels(seg, c.hu.grid(), ro); });
  EXPECT_NE(e.find(seg.string()), std::string::npos) << e;
  EXPECT_NE(e.find("FrameOfReferenceUID 1.2.3.4.5 differs from the CT's " + c.forUid),
            std::string::npos)
      << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

TEST(DicomSeg, GeometryMismatchNamesTheFileAndWhatDiffers) {
  const Case c = makeCase("ct_geo");
  const fs::path seg = writeSeg(c, "geo.seg.dcm");
  struct Variant {
    const char* name;
    ablate::testing::SeriesSpec spec;
    const char* expect;
  };
  std::vector<Variant> vs;
  vs.push_back({"spacing", oddSpec(), "PixelSpacing"});
  vs.back().spec.pixelMm = 0.8;
  vs.push_back({"size", oddSpec(), "Rows x Columns 11 x 15 differ from the CT's 12 x 15"});
  vs.back().spec.ny = 12;
  vs.push_back({"shift", oddSpec(), "lies off the CT's grid"});
  vs.back().spec.originXMm += 0.35;
  vs.push_back({"slices", oddSpec(), "lies outside the CT's 2 slices"});
  vs.back().spec.zMm = {0.0, 2.0};
  vs.push_back({"halfslice", oddSpec(), "from its nearest slice"});
  vs.back().spec.zMm = {1.0, 3.0, 5.0, 7.0, 9.0, 11.0};
  for (const Variant& v : vs) {
    const ablate::HuVolume other = ablate::io::readCt([&] {
      fs::path d = tmpDir() / (std::string("ct_geo_") + v.name);
      ablate::testing::writeSeries(d, v.spec);
      return d;
    }());
    const std::string e = errorOf([&] { (void)ablate::io::readLabels(seg, other.grid()); });
    EXPECT_NE(e.find(seg.string()), std::string::npos) << v.name << ": " << e;
    EXPECT_NE(e.find(v.expect), std::string::npos) << v.name << ": " << e;
  }
}

TEST(DicomSeg, TruncatedOrCorruptFileIsAnErrorNamingIt) {
  const Case c = makeCase("ct_trunc");
  const fs::path seg = writeSeg(c, "whole.seg.dcm");
  std::ifstream in(seg, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), {}};
  for (const std::size_t keep :
       {std::size_t(0), std::size_t(100), std::size_t(200), bytes.size() / 2, bytes.size() - 3}) {
    const fs::path cut = tmpDir() / ("cut_" + std::to_string(keep) + ".dcm");
    std::ofstream(cut, std::ios::binary).write(bytes.data(), std::streamsize(keep));
    const std::string e = errorOf([&] { (void)ablate::io::readLabels(cut, c.hu.grid()); });
    EXPECT_NE(e.find(cut.string()), std::string::npos) << keep << ": " << e;
    EXPECT_NE(e.find("truncated"), std::string::npos) << keep << ": " << e;
  }
  // A CT slice is DICOM but no SEG.
  const fs::path slice = fs::directory_iterator(c.ct)->path();
  const std::string e = errorOf([&] { (void)ablate::io::readLabels(slice, c.hu.grid()); });
  EXPECT_NE(e.find(slice.string() + ": not a DICOM SEG"), std::string::npos) << e;
}

TEST(DicomSeg, FolderHoldingOneSegIsReadAndSeveralAreAnError) {
  const Case c = makeCase("ct_folder");
  const fs::path dir = tmpDir() / "segfolder";
  fs::create_directories(dir);
  const fs::path seg = writeSeg(c, "segfolder/a.dcm");
  std::ofstream(dir / "notes.txt") << "not DICOM\n";
  const auto m = ablate::io::readLabels(dir, c.hu.grid());
  EXPECT_EQ(m.names.at(1), "ablation zone");
  fs::copy_file(seg, dir / "b.dcm");
  const std::string e = errorOf([&] { (void)ablate::io::readLabels(dir, c.hu.grid()); });
  EXPECT_NE(e.find("folder holds 2 DICOM SEG files (a.dcm b.dcm)"), std::string::npos) << e;
  // The CT folder itself holds none.
  const std::string none = errorOf([&] { (void)ablate::io::readLabels(c.ct, c.hu.grid()); });
  EXPECT_NE(none.find("holds no DICOM SEG file"), std::string::npos) << none;
}

TEST(DicomSeg, OnACtThatIsNotDicomItIsMatchedByGeometryAlone) {
  const Case c = makeCase("ct_nifti");
  const fs::path seg = writeSeg(c, "nifti.seg.dcm");
  const fs::path nii = tmpDir() / "ct.nii.gz";
  ablate::io::writeVolume(nii, c.hu);  // NIfTI keeps the geometry in float32
  const ablate::HuVolume ct = ablate::io::readCt(nii);
  EXPECT_EQ(ablate::io::ctFrameOfReference(nii), "");
  const auto m = ablate::io::readLabels(seg, ct.grid(), {});
  std::size_t n = 0;
  for (std::size_t v = 0; v < m.labels.size(); ++v) {
    ASSERT_EQ(m.labels[v] != 0, c.zone[v] != 0) << "voxel " << v;
    n += m.labels[v] != 0 ? 1 : 0;
  }
  EXPECT_EQ(n, 19U);
}
