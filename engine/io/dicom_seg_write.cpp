// DICOM SEG out (DCMTK's dcmseg): binary segments on a CT series' grid, referencing that series,
// read back before they are renamed into place. Also the CT series scan both sides need
// (which files, their UIDs, the Frame of Reference).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmfg/fgderimg.h>
#include <dcmtk/dcmfg/fgfracon.h>
#include <dcmtk/dcmfg/fgpixmsr.h>
#include <dcmtk/dcmfg/fgplanor.h>
#include <dcmtk/dcmfg/fgplanpo.h>
#include <dcmtk/dcmfg/fgseg.h>
#include <dcmtk/dcmiod/iodreferences.h>
#include <dcmtk/dcmseg/segdoc.h>
#include <dcmtk/dcmseg/segment.h>
#include <glm/geometric.hpp>

#include "ablate/error.hpp"
#include "dicom_seg_detail.hpp"

namespace ablate::io {
namespace fs = std::filesystem;

namespace {

struct CtSlice {
  fs::path file;
  std::string sopClass, sopInstance;
  glm::dvec3 positionMm{0.0};
};

// The CT slices of the series readCt(folder, opt) loads (header only), in folder order. The
// first one's dataset is kept: the SEG takes its patient, study and Frame of Reference.
struct CtSeries {
  std::vector<CtSlice> slices;
  std::unique_ptr<DcmFileFormat> first;
  std::string studyUid, seriesUid, forUid;
};

glm::dvec3 positionOf(DcmItem& item, const fs::path& file) {
  glm::dvec3 p(0.0);
  for (int a = 0; a < 3; ++a) {
    Float64 v = 0.0;
    if (item.findAndGetFloat64(DCM_ImagePositionPatient, v, unsigned(a)).bad()) {
      throw InputError(file.string(), "missing or malformed ImagePositionPatient");
    }
    p[a] = v;
  }
  return p;
}

CtSeries scanCtSeries(const fs::path& folder, const CtReadOptions& opt) {
  CtSeries out;
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    if (e.is_regular_file(ec)) {
      files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    std::unique_ptr<DcmFileFormat> ff;
    try {
      ff = detail::loadDicom(f, true);
    } catch (const InputError&) {
      continue;  // not DICOM: readCt skips such files as well
    }
    DcmDataset& ds = *ff->getDataset();
    const std::string series = detail::dicomString(ds, DCM_SeriesInstanceUID);
    if (detail::dicomString(ds, DCM_Modality) != "CT" ||
        (!opt.seriesUid.empty() && series != opt.seriesUid)) {
      continue;
    }
    if (out.seriesUid.empty()) {
      out.seriesUid = series;
    } else if (series != out.seriesUid) {
      throw InputError(folder.string(), "folder holds several CT series; choose one by "
                                        "SeriesInstanceUID");
    }
    out.slices.push_back({f, detail::dicomString(ds, DCM_SOPClassUID),
                          detail::dicomString(ds, DCM_SOPInstanceUID), positionOf(ds, f)});
    if (!out.first) {
      out.studyUid = detail::dicomString(ds, DCM_StudyInstanceUID);
      out.forUid = detail::dicomString(ds, DCM_FrameOfReferenceUID);
      out.first = std::move(ff);
    }
  }
  if (out.slices.empty()) {
    throw InputError(folder.string(), "folder holds no CT slices");
  }
  return out;
}

// Each grid slice's CT file: the slice whose position lies on it.
std::vector<const CtSlice*> slicesOnGrid(const CtSeries& ct, const Grid& g, const fs::path& folder) {
  std::vector<const CtSlice*> byK(std::size_t(g.size.z), nullptr);
  for (const CtSlice& s : ct.slices) {
    const glm::dvec3 d = s.positionMm - g.originMm;
    const double along = glm::dot(d, g.direction[2]) / g.spacingMm.z;
    const long k = std::lround(along);
    if (std::abs(along - double(k)) * g.spacingMm.z > kSegMatchPolicy.positionToleranceMm ||
        k < 0 || k >= g.size.z) {
      throw InputError(s.file.string(), "slice lies off the grid the segmentation was made on");
    }
    byK[std::size_t(k)] = &s;
  }
  for (std::size_t k = 0; k < byK.size(); ++k) {
    if (byK[k] == nullptr) {
      throw InputError(folder.string(), "no CT slice for slice " + std::to_string(k) +
                                            " of the segmentation's grid");
    }
  }
  return byK;
}

std::string ds(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);  // DS holds at most 16 characters
  return buf;
}

std::string newUid() {
  char buf[100];
  dcmGenerateUniqueIdentifier(buf, SITE_INSTANCE_UID_ROOT);
  return buf;
}

void require(const OFCondition& c, const fs::path& path, const char* what) {
  if (c.bad()) {
    throw InputError(path.string(), std::string("cannot write DICOM SEG (") + what + "): " + c.text());
  }
}

std::unique_ptr<DcmSegmentation> createSeg(const CtSeries& ct, const Grid& g, const fs::path& path) {
  IODGeneralEquipmentModule::EquipmentInfo eq("Ablate", "ablate", "1", "1");
  ContentIdentificationMacro ci("1", "ABLATION", "Ablate run: ablation zone", "");
  DcmSegmentation* raw = nullptr;
  require(DcmSegmentation::createBinarySegmentation(raw, Uint16(g.size.y), Uint16(g.size.x), eq, ci),
          path, "create");
  std::unique_ptr<DcmSegmentation> seg(raw);
  // Patient, study and Frame of Reference exactly as the CT has them: nothing it lacks.
  require(seg->importFromSourceImage(*ct.first->getDataset()), path, "patient and study");
  seg->getSeries().setSeriesDescription("Ablate ablation zone");
  seg->getSeries().setSeriesNumber("9901");
  FGPixelMeasures px;
  px.setPixelSpacing((ds(g.spacingMm.y) + "\\" + ds(g.spacingMm.x)).c_str());
  px.setSliceThickness(ds(g.spacingMm.z).c_str());
  px.setSpacingBetweenSlices(ds(g.spacingMm.z).c_str());
  FGPlaneOrientationPatient po;
  const glm::dvec3 r = g.direction[0], c = g.direction[1];
  po.setImageOrientationPatient(ds(r.x).c_str(), ds(r.y).c_str(), ds(r.z).c_str(),
                                ds(c.x).c_str(), ds(c.y).c_str(), ds(c.z).c_str());
  require(seg->addForAllFrames(px), path, "pixel measures");
  require(seg->addForAllFrames(po), path, "plane orientation");
  const std::string dimUid = newUid();
  IODMultiframeDimensionModule& dims = seg->getDimensions();
  require(dims.addDimensionIndex(DCM_ReferencedSegmentNumber, dimUid.c_str(),
                                 DCM_SegmentIdentificationSequence, "ReferencedSegmentNumber"),
          path, "dimensions");
  require(dims.addDimensionIndex(DCM_ImagePositionPatient, dimUid.c_str(),
                                 DCM_PlanePositionSequence, "ImagePositionPatient"),
          path, "dimensions");
  IODReferences refs;
  for (const CtSlice& s : ct.slices) {
    refs.add(new IODImageReference("", ct.studyUid.c_str(), ct.seriesUid.c_str(),
                                   s.sopInstance.c_str(), s.sopClass.c_str()));
  }
  seg->getCommonInstanceReference().addReferences(refs, ct.studyUid.c_str());
  return seg;
}

void addSegment(DcmSegmentation& seg, const SegmentSpec& spec, const fs::path& path) {
  // SNOMED CT: morphologically altered structure; necrosis (the ablated zone) or neoplasm.
  const CodeSequenceMacro category("49755003", "SCT", "Morphologically Altered Structure");
  const CodeSequenceMacro type = spec.kind == SegmentKind::Tumour
                                     ? CodeSequenceMacro("108369006", "SCT", "Neoplasm")
                                     : CodeSequenceMacro("6574001", "SCT", "Necrosis");
  DcmSegment* segment = nullptr;
  require(DcmSegment::create(segment, spec.label.c_str(), category, type,
                             DcmSegTypes::SAT_AUTOMATIC, "Ablate"),
          path, "segment");
  Uint16 number = 0;
  require(seg.addSegment(segment, number), path, "segment");
}

// One frame per slice with voxels in the segment (one empty frame when it has none).
void addFrames(DcmSegmentation& seg, Uint16 number, const Volume<std::uint8_t>& mask,
               const std::vector<const CtSlice*>& byK, const fs::path& path) {
  const Grid& g = mask.grid();
  const std::size_t slice = std::size_t(g.size.x) * std::size_t(g.size.y);
  std::vector<Uint8> px(slice);
  bool any = false;
  for (int k = 0; k < g.size.z; ++k) {
    const std::uint8_t* src = mask.values().data() + std::size_t(k) * slice;
    const bool has = std::any_of(src, src + slice, [](std::uint8_t v) { return v != 0; });
    if (!has && (any || k + 1 < g.size.z)) {
      continue;
    }
    any = true;
    std::transform(src, src + slice, px.begin(), [](std::uint8_t v) { return Uint8(v != 0); });
    const glm::dvec3 p = g.originMm + double(k) * g.spacingMm.z * g.direction[2];
    FGPlanePosPatient pos;
    pos.setImagePositionPatient(ds(p.x).c_str(), ds(p.y).c_str(), ds(p.z).c_str());
    FGFrameContent content;
    content.setDimensionIndexValues(number, 0);
    content.setDimensionIndexValues(Uint32(k + 1), 1);
    FGSegmentation segFg;
    segFg.setReferencedSegmentNumber(number);
    ImageSOPInstanceReferenceMacro* src0 = nullptr;
    require(ImageSOPInstanceReferenceMacro::create(byK[std::size_t(k)]->sopClass.c_str(),
                                                   byK[std::size_t(k)]->sopInstance.c_str(), src0),
            path, "source image");
    const std::unique_ptr<ImageSOPInstanceReferenceMacro> own(src0);
    const std::unique_ptr<FGDerivationImage> derivation(DcmSegmentation::createDerivationImageFG(
        OFVector<ImageSOPInstanceReferenceMacro>(1, *src0), "Ablate ablation simulation"));
    OFVector<FGBase*> groups;
    groups.push_back(&pos);
    groups.push_back(&content);
    groups.push_back(&segFg);
    if (derivation) {
      groups.push_back(derivation.get());
    }
    require(seg.addFrame(px.data(), number, groups), path, "frame");
  }
}

}  // namespace

bool isDicomSeries(const fs::path& ctPath) {
  std::error_code ec;
  return fs::is_directory(ctPath, ec);
}

std::string ctFrameOfReference(const fs::path& ctPath, const CtReadOptions& opt) {
  return isDicomSeries(ctPath) ? scanCtSeries(ctPath, opt).forUid : std::string();
}

void writeDicomSeg(const fs::path& path, const fs::path& ctSeries, const CtReadOptions& ctOpt,
                   const std::vector<SegmentSpec>& segments) {
  ABLATE_CHECK(!segments.empty() && segments.size() < 256);
  const Grid& g = segments.front().mask->grid();
  for (const SegmentSpec& s : segments) {
    ABLATE_CHECK(s.mask != nullptr && s.mask->grid() == g);
  }
  if (g.size.x > 65535 || g.size.y > 65535) {
    throw InputError(path.string(), "cannot write DICOM SEG: slices larger than 65535 voxels");
  }
  const CtSeries ct = scanCtSeries(ctSeries, ctOpt);
  const std::vector<const CtSlice*> byK = slicesOnGrid(ct, g, ctSeries);
  const std::unique_ptr<DcmSegmentation> seg = createSeg(ct, g, path);
  for (std::size_t i = 0; i < segments.size(); ++i) {
    addSegment(*seg, segments[i], path);
    addFrames(*seg, Uint16(i + 1), *segments[i].mask, byK, path);
  }
  static std::atomic<unsigned> counter{0};
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  const fs::path tmp = dir / ("." + path.filename().string() + ".tmp-" +
                              std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::error_code ec;
  try {
    require(seg->saveFile(tmp.c_str()), path, "save");
    // Validated by the reader users have: every segment back, voxel for voxel.
    LabelReadOptions ro;
    ro.frameOfReferenceUid = ct.forUid;
    for (std::size_t i = 0; i < segments.size(); ++i) {
      const LabelVolume back = readDicomSegment(tmp, g, int(i + 1), ro);
      for (std::size_t v = 0; v < back.size(); ++v) {
        if (back[v] != std::uint8_t((*segments[i].mask)[v] != 0)) {
          throw InputError(path.string(), "written DICOM SEG reads back differently (segment " +
                                              std::to_string(i + 1) + ", voxel " +
                                              std::to_string(v) + ")");
        }
      }
    }
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string(), "cannot move the written file into place: " + ec.message());
  }
}

}  // namespace ablate::io
