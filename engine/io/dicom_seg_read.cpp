// DICOM SEG in (DCMTK's dcmseg): segments onto the CT grid, matched by Frame of Reference and
// by geometry; frames placed by their own ImagePositionPatient. The label-map side of the
// public header (readLabels) calls in here through io_detail; readDicomSegment is public.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcdict.h>
#include <dcmtk/dcmfg/fginterface.h>
#include <dcmtk/dcmfg/fgpixmsr.h>
#include <dcmtk/dcmfg/fgplanor.h>
#include <dcmtk/dcmfg/fgplanpo.h>
#include <dcmtk/dcmfg/fgseg.h>
#include <dcmtk/dcmseg/segdoc.h>
#include <dcmtk/dcmseg/segment.h>
#include <dcmtk/dcmseg/segutils.h>
#include <dcmtk/oflog/oflog.h>
#include <glm/geometric.hpp>

#include "ablate/error.hpp"
#include "ablate/regular_file.hpp"
#include "dicom_seg_detail.hpp"

namespace ablate::io {
namespace fs = std::filesystem;

namespace detail {

void quietDcmtk() {
  static const bool once = [] {
    OFLog::configure(OFLogger::OFF_LOG_LEVEL);
    return true;
  }();
  (void)once;
}

std::unique_ptr<DcmFileFormat> loadDicom(const fs::path& file, bool headerOnly) {
  quietDcmtk();
  if (!dcmDataDict.isDictionaryLoaded()) {
    throw InputError(file.string(), "cannot read DICOM: DCMTK's data dictionary is not installed "
                                    "(libdcmtk17, dicom.dic)");
  }
  requireRegularFile(file, "DICOM file");
  auto ff = std::make_unique<DcmFileFormat>();
  const OFCondition c =
      headerOnly ? ff->loadFileUntilTag(file.c_str(), EXS_Unknown, EGL_noChange, DCM_MaxReadLength,
                                        ERM_autoDetect, DCM_PixelData)
                 : ff->loadFile(file.c_str());
  if (c.bad()) {
    throw InputError(file.string(),
                     std::string("cannot parse as DICOM (truncated or corrupted?): ") + c.text());
  }
  return ff;
}

std::string dicomString(DcmItem& item, const DcmTagKey& tag) {
  OFString v;
  if (item.findAndGetOFStringArray(tag, v).bad()) {
    return {};
  }
  std::string s = v.c_str();
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) {
    s.pop_back();
  }
  return s;
}

}  // namespace detail

namespace {

bool hasPreamble(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::array<char, 132> head{};
  in.read(head.data(), head.size());
  return in.gcount() == 132 && std::string(head.data() + 128, 4) == "DICM";
}

std::string vecText(const glm::dvec3& v) {
  std::ostringstream os;
  os << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return os.str();
}

// A SEG file loaded and checked against the CT grid: which slice each frame lies on.
struct SegOnGrid {
  std::unique_ptr<DcmFileFormat> file;
  std::unique_ptr<DcmSegmentation> seg;
  int rows = 0, cols = 0;
  std::vector<int> sliceOfFrame;
  std::vector<int> segmentOfFrame;
  std::map<int, std::string> names;  // SegmentNumber -> SegmentLabel
};

template <class FG>
FG* frameGroup(DcmSegmentation& seg, std::size_t frame, DcmFGTypes::E_FGType type,
               const fs::path& path, const char* what) {
  auto* fg = dynamic_cast<FG*>(seg.getFunctionalGroups().get(Uint32(frame), type));
  if (fg == nullptr) {
    throw InputError(path.string(), "frame " + std::to_string(frame + 1) + " has no " + what);
  }
  return fg;
}

void checkIdentity(const fs::path& path, DcmSegmentation& seg, const LabelReadOptions& opt) {
  if (seg.getSegmentationType() != DcmSegTypes::ST_BINARY) {
    throw InputError(path.string(), "only BINARY DICOM SEG is supported (this is FRACTIONAL)");
  }
  OFString forUid;
  seg.getFrameOfReference().getFrameOfReferenceUID(forUid);
  if (!opt.frameOfReferenceUid.empty() && std::string(forUid.c_str()) != opt.frameOfReferenceUid) {
    throw InputError(path.string(),
                     "FrameOfReferenceUID " + std::string(forUid.empty() ? "(none)" : forUid.c_str()) +
                         " differs from the CT's " + opt.frameOfReferenceUid +
                         "; the SEG belongs to another series");
  }
}

// The frame's geometry against the CT grid: returns the CT slice it lies on.
int sliceOf(DcmSegmentation& seg, std::size_t f, const Grid& g, const fs::path& path) {
  const SegMatchPolicy& tol = kSegMatchPolicy;
  const std::string frame = "frame " + std::to_string(f + 1) + ": ";
  auto* px = frameGroup<FGPixelMeasures>(seg, f, DcmFGTypes::EFG_PIXELMEASURES, path,
                                         "PixelMeasuresSequence");
  Float64 rowMm = 0.0, colMm = 0.0;
  if (px->getPixelSpacing(rowMm, 0).bad() || px->getPixelSpacing(colMm, 1).bad()) {
    throw InputError(path.string(), frame + "missing PixelSpacing");
  }
  if (std::abs(colMm - g.spacingMm.x) > tol.spacingTolerance * g.spacingMm.x ||
      std::abs(rowMm - g.spacingMm.y) > tol.spacingTolerance * g.spacingMm.y) {
    std::ostringstream os;
    os << frame << "PixelSpacing " << rowMm << "\\" << colMm << " mm differs from the CT's "
       << g.spacingMm.y << "\\" << g.spacingMm.x << " mm";
    throw InputError(path.string(), os.str());
  }
  auto* po = frameGroup<FGPlaneOrientationPatient>(seg, f, DcmFGTypes::EFG_PLANEORIENTPATIENT,
                                                   path, "PlaneOrientationSequence");
  glm::dvec3 row(0.0), col(0.0);
  if (po->getImageOrientationPatient(row.x, row.y, row.z, col.x, col.y, col.z).bad()) {
    throw InputError(path.string(), frame + "missing ImageOrientationPatient");
  }
  if (glm::length(row - g.direction[0]) > tol.directionTolerance ||
      glm::length(col - g.direction[1]) > tol.directionTolerance) {
    throw InputError(path.string(), frame + "ImageOrientationPatient " + vecText(row) +
                                        vecText(col) + " differs from the CT's " +
                                        vecText(g.direction[0]) + vecText(g.direction[1]));
  }
  auto* pp = frameGroup<FGPlanePosPatient>(seg, f, DcmFGTypes::EFG_PLANEPOSPATIENT, path,
                                           "PlanePositionSequence");
  glm::dvec3 pos(0.0);
  if (pp->getImagePositionPatient(pos.x, pos.y, pos.z).bad()) {
    throw InputError(path.string(), frame + "missing ImagePositionPatient");
  }
  const glm::dvec3 d = pos - g.originMm;
  const double along = glm::dot(d, g.direction[2]) / g.spacingMm.z;
  const double k = std::round(along);
  const double inPlaneMm = glm::length(d - glm::dot(d, g.direction[2]) * g.direction[2]);
  if (inPlaneMm > tol.positionToleranceMm ||
      std::abs(along - k) * g.spacingMm.z > tol.positionToleranceMm) {
    std::ostringstream os;
    os << frame << "ImagePositionPatient " << vecText(pos) << " mm lies off the CT's grid ("
       << inPlaneMm << " mm in plane from its origin " << vecText(g.originMm) << ", "
       << std::abs(along - k) * g.spacingMm.z << " mm from its nearest slice; tolerance "
       << tol.positionToleranceMm << " mm)";
    throw InputError(path.string(), os.str());
  }
  if (k < 0 || k >= g.size.z) {
    throw InputError(path.string(), frame + "ImagePositionPatient " + vecText(pos) +
                                        " mm lies outside the CT's " + std::to_string(g.size.z) +
                                        " slices");
  }
  return int(k);
}

std::map<int, std::string> segmentNames(DcmSegmentation& seg, const fs::path& path) {
  const std::size_t n = seg.getNumberOfSegments();
  if (n == 0 || n > 255) {
    throw InputError(path.string(),
                     "holds " + std::to_string(n) + " segments; expected 1..255");
  }
  std::map<int, std::string> names;
  std::set<std::string> seen;
  for (std::size_t s = 1; s <= n; ++s) {
    OFString label;
    DcmSegment* segment = seg.getSegment(s);
    if (segment != nullptr) {
      segment->getSegmentLabel(label);
    }
    std::string name = label.empty() ? "segment " + std::to_string(s) : label.c_str();
    if (!seen.insert(name).second) {
      throw InputError(path.string(), "two segments are labelled \"" + name +
                                          "\"; label names must be unique");
    }
    names[int(s)] = name;
  }
  return names;
}

SegOnGrid openSeg(const fs::path& path, const Grid& g, const LabelReadOptions& opt) {
  SegOnGrid out;
  out.file = detail::loadDicom(path, false);
  DcmDataset& ds = *out.file->getDataset();
  const std::string sopClass = detail::dicomString(ds, DCM_SOPClassUID);
  if (sopClass != detail::kSegSopClassUid) {
    throw InputError(path.string(), "not a DICOM SEG (SOPClassUID " +
                                        (sopClass.empty() ? "missing" : sopClass) + ", modality " +
                                        detail::dicomString(ds, DCM_Modality) + ")");
  }
  DcmSegmentation* seg = nullptr;
  const OFCondition c = DcmSegmentation::loadDataset(ds, seg);
  out.seg.reset(seg);
  if (c.bad() || seg == nullptr) {
    throw InputError(path.string(), std::string("cannot read as DICOM SEG: ") + c.text());
  }
  checkIdentity(path, *seg, opt);
  Uint16 rows = 0, cols = 0;
  ds.findAndGetUint16(DCM_Rows, rows);
  ds.findAndGetUint16(DCM_Columns, cols);
  out.rows = rows;
  out.cols = cols;
  if (out.cols != g.size.x || out.rows != g.size.y) {
    throw InputError(path.string(), "Rows x Columns " + std::to_string(out.rows) + " x " +
                                        std::to_string(out.cols) + " differ from the CT's " +
                                        std::to_string(g.size.y) + " x " +
                                        std::to_string(g.size.x));
  }
  out.names = segmentNames(*seg, path);
  const std::size_t frames = seg->getNumberOfFrames();
  if (frames == 0) {
    throw InputError(path.string(), "holds no frames");
  }
  for (std::size_t f = 0; f < frames; ++f) {
    auto* fs = frameGroup<FGSegmentation>(*seg, f, DcmFGTypes::EFG_SEGMENTATION, path,
                                          "SegmentIdentificationSequence");
    Uint16 number = 0;
    fs->getReferencedSegmentNumber(number);
    if (out.names.count(int(number)) == 0) {
      throw InputError(path.string(), "frame " + std::to_string(f + 1) +
                                          " refers to segment " + std::to_string(number) +
                                          ", which the SEG does not define");
    }
    out.segmentOfFrame.push_back(int(number));
    out.sliceOfFrame.push_back(sliceOf(*seg, f, g, path));
  }
  return out;
}

// Calls visit(segment, slice, pixels) for each frame, its pixels unpacked to one byte each
// (rows x columns, row-major: the CT slice's voxel order).
void forEachFrame(SegOnGrid& s, const fs::path& path,
                  const std::function<void(int, int, const std::uint8_t*)>& visit) {
  for (std::size_t f = 0; f < s.segmentOfFrame.size(); ++f) {
    const DcmIODTypes::Frame* packed = s.seg->getFrame(f);
    const std::size_t need = DcmSegUtils::getBytesForBinaryFrame(std::size_t(s.rows) * std::size_t(s.cols));
    if (packed == nullptr || packed->pixData == nullptr || packed->length < need) {
      throw InputError(path.string(), "frame " + std::to_string(f + 1) +
                                          " has no or too little pixel data (truncated?)");
    }
    std::unique_ptr<DcmIODTypes::Frame> bytes(
        DcmSegUtils::unpackBinaryFrame(packed, Uint16(s.rows), Uint16(s.cols)));
    if (!bytes || bytes->length < std::size_t(s.rows) * std::size_t(s.cols)) {
      throw InputError(path.string(), "frame " + std::to_string(f + 1) + " cannot be unpacked");
    }
    visit(s.segmentOfFrame[f], s.sliceOfFrame[f], bytes->pixData);
  }
}

}  // namespace

namespace detail {

fs::path findDicomSeg(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) {
    // A `.dcm` file is taken for DICOM even when it is cut before its preamble.
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    const bool dicom = ext == ".dcm" || hasPreamble(path);
    return fs::is_regular_file(path, ec) && dicom ? path : fs::path();
  }
  std::vector<fs::path> segs;
  for (const auto& e : fs::directory_iterator(path, ec)) {
    if (!e.is_regular_file(ec) || !hasPreamble(e.path())) {
      continue;  // a FIFO or device is skipped by type, never opened
    }
    const auto ff = loadDicom(e.path(), true);
    if (dicomString(*ff->getDataset(), DCM_SOPClassUID) == kSegSopClassUid) {
      segs.push_back(e.path());
    }
  }
  std::sort(segs.begin(), segs.end());
  if (segs.size() > 1) {
    std::string list;
    for (const auto& s : segs) {
      list += " " + s.filename().string();
    }
    throw InputError(path.string(), "folder holds " + std::to_string(segs.size()) +
                                        " DICOM SEG files (" + list.substr(1) + "); name one");
  }
  return segs.empty() ? fs::path() : segs.front();
}

LabelMap readDicomSeg(const fs::path& file, const Grid& ctGrid, const LabelReadOptions& opt) {
  SegOnGrid s = openSeg(file, ctGrid, opt);
  std::vector<std::uint8_t> labels(ctGrid.voxelCount(), 0);
  const std::size_t slice = std::size_t(s.rows) * std::size_t(s.cols);
  forEachFrame(s, file, [&](int segment, int k, const std::uint8_t* px) {
    std::uint8_t* dst = labels.data() + std::size_t(k) * slice;
    for (std::size_t i = 0; i < slice; ++i) {
      if (px[i] != 0) {
        dst[i] = std::max(dst[i], std::uint8_t(segment));  // the higher SegmentNumber wins
      }
    }
  });
  LabelMap out;
  out.labels = LabelVolume(ctGrid, std::move(labels));
  out.names = std::move(s.names);
  return out;
}

}  // namespace detail

LabelVolume readDicomSegment(const fs::path& path, const Grid& ctGrid, int segmentNumber,
                             const LabelReadOptions& opt) {
  const fs::path file = detail::findDicomSeg(path);
  if (file.empty()) {
    throw InputError(path.string(), "not a DICOM SEG file or a folder holding one");
  }
  SegOnGrid s = openSeg(file, ctGrid, opt);
  if (s.names.count(segmentNumber) == 0) {
    throw InputError(file.string(), "has no segment " + std::to_string(segmentNumber));
  }
  std::vector<std::uint8_t> mask(ctGrid.voxelCount(), 0);
  const std::size_t slice = std::size_t(s.rows) * std::size_t(s.cols);
  forEachFrame(s, file, [&](int segment, int k, const std::uint8_t* px) {
    if (segment != segmentNumber) {
      return;
    }
    std::uint8_t* dst = mask.data() + std::size_t(k) * slice;
    for (std::size_t i = 0; i < slice; ++i) {
      dst[i] = std::uint8_t(dst[i] | std::uint8_t(px[i] != 0));
    }
  });
  return LabelVolume(ctGrid, std::move(mask));
}

}  // namespace ablate::io
