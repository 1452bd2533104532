// CT and label-map IO through ITK (NIfTI, NRRD, MetaImage, DICOM via GDCM). ITK stays in this
// object library; the public header speaks only in ablate volumes.
// Longer than the ~600-line guide (about 750): the ITK reader and writer templates for every
// format and pixel type share file-local helpers over ITK types that must not reach a header;
// the format checks already live in preflight.cpp, nifti_check.cpp and dicom_check.cpp, and a
// split per format (DICOM series apart) is the next step.
#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gdcmScanner.h>
#include <gdcmTag.h>
#include <gdcmTrace.h>
#include <itkGDCMImageIO.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageSeriesReader.h>
#include <itkMetaDataObject.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>
#include <itkVectorImage.h>
#include <glm/geometric.hpp>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "ablate/regular_file.hpp"
#include "io_detail.hpp"

namespace ablate::io {
namespace fs = std::filesystem;

namespace {

enum class Format { Dicom, Nifti, Nrrd, SegNrrd, Meta, Inv3 };

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}
bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Format formatOf(const fs::path& path) {
  if (fs::is_directory(path)) {
    return Format::Dicom;
  }
  const std::string name = lower(path.filename().string());
  if (endsWith(name, ".seg.nrrd")) {
    return Format::SegNrrd;
  }
  if (endsWith(name, ".nii") || endsWith(name, ".nii.gz")) {
    return Format::Nifti;
  }
  if (endsWith(name, ".nrrd") || endsWith(name, ".nhdr")) {
    return Format::Nrrd;
  }
  if (endsWith(name, ".mha") || endsWith(name, ".mhd")) {
    return Format::Meta;
  }
  if (endsWith(name, ".inv3")) {
    return Format::Inv3;
  }
  throw InputError(path.string(),
                   "unknown image format; expected a DICOM folder, .nii, .nii.gz, .nrrd, .nhdr, "
                   ".seg.nrrd, .mha, .mhd or .inv3");
}

const char* formatName(Format f) {
  switch (f) {
    case Format::Dicom:
      return "DICOM";
    case Format::Nifti:
      return "NIfTI";
    case Format::Nrrd:
      return "NRRD";
    case Format::SegNrrd:
      return "Slicer segmentation NRRD";
    case Format::Meta:
      return "MetaImage";
    case Format::Inv3:
      return "InVesalius";
  }
  return "image";
}

itk::ImageIOBase::Pointer makeIo(Format f) {
  // Explicit ImageIO objects: no reliance on ITK's factory registration (ITK_USE_FILE).
  switch (f) {
    case Format::Nifti:
      return itk::NiftiImageIO::New().GetPointer();
    case Format::Nrrd:
    case Format::SegNrrd:
      return itk::NrrdImageIO::New().GetPointer();
    case Format::Meta:
      return itk::MetaImageIO::New().GetPointer();
    case Format::Dicom:
      return itk::GDCMImageIO::New().GetPointer();
    case Format::Inv3:
      break;
  }
  ABLATE_CHECK(false);
  return nullptr;
}

void requireFile(const fs::path& path, Format f) {
  requireRegularFile(path, std::string(formatName(f)) + " image");
  std::error_code ec;
  if (fs::file_size(path, ec) == 0) {
    throw InputError(path.string(), "file is empty");
  }
}

// ITK's exception text spans lines and quotes object addresses: keep its first line, which
// says what failed, and drop the "itk::ERROR: NrrdImageIO(0x...):" prefix.
std::string firstLine(const itk::ExceptionObject& e) {
  std::string d = e.GetDescription();
  d = d.substr(0, d.find('\n'));
  if (const auto p = d.find("): "); p != std::string::npos && d.find("(0x") < p) {
    d = d.substr(p + 3);
  }
  return d;
}

// A folder (DICOM) or a regular file; a FIFO or device is refused by type before it is opened.
void requireFileOrFolder(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    throw InputError(path.string(), "file or folder not found");
  }
  if (!fs::is_directory(path, ec)) {
    requireRegularFile(path, "an image file or a DICOM folder");
  }
}

template <class ImageT>
Grid gridOf(const ImageT& image) {
  Grid g;
  const auto size = image.GetLargestPossibleRegion().GetSize();
  const auto& sp = image.GetSpacing();
  const auto& org = image.GetOrigin();
  const auto& dir = image.GetDirection();
  for (int a = 0; a < 3; ++a) {
    g.size[a] = int(size[unsigned(a)]);
    g.spacingMm[a] = sp[unsigned(a)];
    g.originMm[a] = org[unsigned(a)];
    for (int r = 0; r < 3; ++r) {
      g.direction[a][r] = dir(unsigned(r), unsigned(a));  // column a
    }
  }
  return g;
}

template <class ImageT>
void setGeometry(ImageT& image, const Grid& g) {
  typename ImageT::RegionType region;
  typename ImageT::SizeType size;
  typename ImageT::SpacingType sp;
  typename ImageT::PointType org;
  typename ImageT::DirectionType dir;
  for (unsigned a = 0; a < 3; ++a) {
    size[a] = itk::SizeValueType(g.size[int(a)]);
    sp[a] = g.spacingMm[int(a)];
    org[a] = g.originMm[int(a)];
    for (unsigned r = 0; r < 3; ++r) {
      dir(r, a) = g.direction[int(a)][int(r)];
    }
  }
  region.SetSize(size);
  image.SetRegions(region);
  image.SetSpacing(sp);
  image.SetOrigin(org);
  image.SetDirection(dir);
}

// The geometry ITK derived from a header, checked before any voxel is read (a NaN spacing or
// a singular direction would reach vnl), and the bytes the voxels need.
std::uint64_t checkedImageBytes(const itk::ImageIOBase& io, const fs::path& path) {
  const unsigned dims = io.GetNumberOfDimensions();
  if (dims < 2 || dims > 3) {
    throw InputError(path.string(),
                     "expected a 2-D or 3-D image, got " + std::to_string(dims) + " dimensions");
  }
  Grid g;
  double bytes = double(io.GetComponentSize()) * double(io.GetNumberOfComponents());
  for (unsigned a = 0; a < 3; ++a) {
    const bool axis = a < dims;
    g.size[int(a)] = axis ? int(std::min<std::size_t>(io.GetDimensions(a), 1U << 31)) : 1;
    g.spacingMm[int(a)] = axis ? io.GetSpacing(a) : 1.0;
    g.originMm[int(a)] = axis ? io.GetOrigin(a) : 0.0;
    const std::vector<double> column = axis ? io.GetDirection(a) : std::vector<double>{};
    for (unsigned r = 0; r < 3; ++r) {
      g.direction[int(a)][int(r)] = r < column.size() ? column[r] : double(a == r);
    }
    bytes *= axis ? double(io.GetDimensions(a)) : 1.0;
  }
  g.validate(path.string().c_str());
  if (!(bytes < 0x1p62)) {
    throw InputError(path.string(), "image size overflows (" + std::to_string(bytes) + " bytes)");
  }
  return std::uint64_t(bytes);
}

// Reads header only, checks a scalar 2-D/3-D image (or `maxComponents` components) whose
// geometry is finite and whose data files hold every voxel.
itk::ImageIOBase::Pointer readHeader(const fs::path& path, Format f, unsigned maxComponents = 1) {
  // ITK's warnings are several lines with object addresses; the checks here say it in one.
  itk::Object::GlobalWarningDisplayOff();
  requireFile(path, f);
  std::optional<detail::MetaHeader> meta;
  if (f == Format::Nifti) {
    detail::checkNiftiFile(path);
  }
  if (f == Format::Meta) {
    meta = detail::checkMetaHeader(path);
  }
  if (f == Format::Nrrd || f == Format::SegNrrd) {
    detail::checkNrrdData(path, 0);
  }
  auto io = makeIo(f);
  try {
    io->SetFileName(path.string());
    if (!io->CanReadFile(path.string().c_str())) {
      throw InputError(path.string(), std::string("not a readable ") + formatName(f) + " file");
    }
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    throw InputError(path.string(),
                     std::string("cannot read ") + formatName(f) + " header: " + firstLine(e), e.what());
  }
  const std::uint64_t need = checkedImageBytes(*io, path);
  if (meta) {
    detail::checkMetaData(path, *meta, need);
  }
  if (f == Format::Nrrd || f == Format::SegNrrd) {
    detail::checkNrrdData(path, need);
  }
  if (io->GetNumberOfComponents() < 1 || io->GetNumberOfComponents() > maxComponents) {
    throw InputError(path.string(),
                     "expected " +
                         std::string(maxComponents == 1
                                         ? "one component per voxel"
                                         : "at most " + std::to_string(maxComponents) + " layers") +
                         ", got " + std::to_string(io->GetNumberOfComponents()));
  }
  return io;
}

template <class ImageT>
typename ImageT::Pointer readImage(const fs::path& path, Format f, itk::ImageIOBase* io) {
  auto reader = itk::ImageFileReader<ImageT>::New();
  reader->SetImageIO(io);
  reader->SetFileName(path.string());
  try {
    reader->Update();
  } catch (const itk::ExceptionObject& e) {
    throw InputError(path.string(), std::string("cannot read ") + formatName(f) +
                                        " voxels (truncated or corrupted?): " + firstLine(e), e.what());
  }
  typename ImageT::Pointer image = reader->GetOutput();
  image->DisconnectPipeline();
  // Metadata (DICOM tags, NRRD key/values) is dropped here on purpose: privacy.
  return image;
}

std::int16_t toHu(float v, const fs::path& path) {
  if (!std::isfinite(v)) {
    throw InputError(path.string(), "CT contains a non-finite value");
  }
  const float r = std::nearbyint(v);
  if (r < -32768.0F || r > 32767.0F) {
    throw InputError(path.string(), "CT value " + std::to_string(v) + " does not fit int16 HU");
  }
  return std::int16_t(r);
}

using FloatImage = itk::Image<float, 3>;

HuVolume huFromFloatImage(const FloatImage& image, const Grid& grid, const fs::path& path) {
  grid.validate(path.string().c_str());
  std::vector<std::int16_t> hu(grid.voxelCount());
  const float* src = image.GetBufferPointer();
  for (std::size_t i = 0; i < hu.size(); ++i) {
    hu[i] = toHu(src[i], path);
  }
  return {grid, std::move(hu)};
}

// ---- DICOM ------------------------------------------------------------------------------

struct Slice {
  std::string file;
  glm::dvec3 positionMm{0.0};
  double along = 0.0;
};

glm::dvec3 parseVec3(const char* s, const std::string& where, const char* tag) {
  glm::dvec3 v(0.0);
  std::string str = s == nullptr ? "" : s;
  std::replace(str.begin(), str.end(), '\\', ' ');
  std::istringstream is(str);
  for (int i = 0; i < 3; ++i) {
    if (!(is >> v[i])) {
      throw InputError(where, std::string("missing or malformed ") + tag);
    }
  }
  return v;
}

std::string trimmed(const char* s) {
  std::string r = s == nullptr ? "" : s;
  while (!r.empty() && (r.back() == ' ' || r.back() == '\0')) {
    r.pop_back();
  }
  while (!r.empty() && r.front() == ' ') {
    r.erase(r.begin());
  }
  return r;
}

// The folder's files, sorted; subfolders are skipped, a FIFO or device is refused by type
// (the scanner would block on it).
std::vector<std::string> dicomFolderFiles(const fs::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_directory(ec)) {
      continue;
    }
    requireRegularFile(e.path(), "DICOM file in a series folder");
    detail::checkDicomMeta(e.path().string(), e.file_size(ec));
    files.push_back(e.path().string());
  }
  if (ec) {
    throw InputError(dir.string(), "cannot list the folder: " + ec.message());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// A DICOM Part 10 file: "DICM" after the 128-byte preamble.
bool hasDicomMagic(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  std::array<char, 132> head{};
  in.read(head.data(), head.size());
  return in.gcount() == 132 && std::string(head.data() + 128, 4) == "DICM";
}

HuVolume readDicomFolder(const fs::path& dir, const CtReadOptions& opt) {
  const std::string where = dir.string();
  // GDCM's warnings go to stderr and may quote header contents: keep them out of user logs.
  gdcm::Trace::WarningOff();
  gdcm::Trace::DebugOff();
  gdcm::Trace::ErrorOff();
  const std::vector<std::string> entries = dicomFolderFiles(dir);
  const gdcm::Tag tSeries(0x0020, 0x000e), tPos(0x0020, 0x0032), tOrient(0x0020, 0x0037),
      tModality(0x0008, 0x0060), tFrames(0x0028, 0x0008);
  gdcm::Scanner scanner;
  for (const auto& t : {tSeries, tPos, tOrient, tModality, tFrames}) {
    scanner.AddTag(t);
  }
  if (entries.empty() || !scanner.Scan(entries)) {
    throw InputError(where, "folder holds no files readable as DICOM");
  }

  std::map<std::string, std::vector<std::string>> bySeries;
  for (const auto& f : entries) {
    if (!scanner.IsKey(f.c_str())) {
      if (hasDicomMagic(f)) {
        throw InputError(f, "cannot parse as DICOM (truncated or corrupted)");
      }
      continue;  // not DICOM (notes, DICOMDIR-less extras)
    }
    if (scanner.GetValue(f.c_str(), tPos) == nullptr) {
      const std::string modality = trimmed(scanner.GetValue(f.c_str(), tModality));
      if (modality == "CT" || (modality.empty() && hasDicomMagic(f))) {
        throw InputError(f, "DICOM file without Modality or ImagePositionPatient (truncated?); "
                            "expected a CT image slice");
      }
      continue;  // not an image slice (structured report, presentation state, ...)
    }
    bySeries[trimmed(scanner.GetValue(f.c_str(), tSeries))].push_back(f);
  }
  if (bySeries.empty()) {
    throw InputError(where, "folder holds no DICOM image slices");
  }

  auto listSeries = [&] {
    std::string s;
    for (const auto& [uid, files] : bySeries) {
      s += "\n  " + uid + " (" + std::to_string(files.size()) + " files, modality " +
           trimmed(scanner.GetValue(files.front().c_str(), tModality)) + ")";
    }
    return s;
  };
  std::string uid;
  if (!opt.seriesUid.empty()) {
    if (bySeries.count(opt.seriesUid) == 0) {
      throw InputError(where, "no series with SeriesInstanceUID " + opt.seriesUid +
                                  "; the folder holds:" + listSeries());
    }
    uid = opt.seriesUid;
  } else if (bySeries.size() > 1) {
    throw InputError(where, "folder holds " + std::to_string(bySeries.size()) +
                                " DICOM series; choose one by SeriesInstanceUID:" + listSeries());
  } else {
    uid = bySeries.begin()->first;
  }

  const auto& files = bySeries[uid];
  std::vector<Slice> slices;
  glm::dvec3 row(0.0), col(0.0);
  for (std::size_t i = 0; i < files.size(); ++i) {
    const char* f = files[i].c_str();
    const std::string fw = files[i];
    const std::string modality = trimmed(scanner.GetValue(f, tModality));
    if (modality != "CT") {
      throw InputError(fw, "modality is \"" + modality + "\"; expected CT");
    }
    const std::string frames = trimmed(scanner.GetValue(f, tFrames));
    if (!frames.empty() && frames != "1") {
      throw InputError(fw, "multi-frame DICOM (" + frames +
                               " frames) is not supported; expected one slice per file");
    }
    std::string o = trimmed(scanner.GetValue(f, tOrient));
    std::replace(o.begin(), o.end(), '\\', ' ');
    std::istringstream is(o);
    glm::dvec3 r, c;
    if (!(is >> r.x >> r.y >> r.z >> c.x >> c.y >> c.z)) {
      throw InputError(fw, "malformed ImageOrientationPatient");
    }
    if (i == 0) {
      row = r;
      col = c;
    } else if (glm::length(r - row) > 1e-4 || glm::length(c - col) > 1e-4) {
      throw InputError(fw, "ImageOrientationPatient differs from the other slices of the series");
    }
    slices.push_back(
        {files[i], parseVec3(scanner.GetValue(f, tPos), fw, "ImagePositionPatient"), 0.0});
  }
  row = glm::normalize(row);
  col = glm::normalize(col);
  const glm::dvec3 normal = glm::normalize(glm::cross(row, col));
  for (auto& s : slices) {
    s.along = glm::dot(s.positionMm, normal);
  }
  std::sort(slices.begin(), slices.end(),
            [](const Slice& a, const Slice& b) { return a.along < b.along; });

  for (const auto& sl : slices) {
    const glm::dvec3 d0 = sl.positionMm - slices.front().positionMm;
    if (glm::length(d0 - glm::dot(d0, normal) * normal) > 1e-2) {
      throw InputError(where,
                       "slice positions are not stacked along the slice normal (gantry tilt or "
                       "sheared series); expected an orthogonal stack, found offset at " +
                           sl.file);
    }
  }
  double pitchMm = 1.0;
  if (slices.size() >= 2) {
    std::vector<double> gaps;
    for (std::size_t i = 1; i < slices.size(); ++i) {
      const double gap = slices[i].along - slices[i - 1].along;
      if (gap < 1e-3) {
        throw InputError(where, "two slices at the same position (" + slices[i - 1].file + ", " +
                                    slices[i].file + ")");
      }
      gaps.push_back(gap);
    }
    std::vector<double> sorted = gaps;
    std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2),
                     sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double tol = std::max(1e-3, opt.sliceSpacingTolerance * median);
    for (std::size_t i = 0; i < gaps.size(); ++i) {
      if (gaps[i] > 1.5 * median) {
        std::ostringstream os;
        os << "missing slice(s): gap of " << gaps[i] << " mm between positions " << slices[i].along
           << " and " << slices[i + 1].along << " mm along the slice normal, expected " << median
           << " mm";
        throw InputError(where, os.str());
      }
      if (std::abs(gaps[i] - median) > tol) {
        std::ostringstream os;
        os << "uneven slice spacing: gap of " << gaps[i] << " mm between positions "
           << slices[i].along << " and " << slices[i + 1].along << " mm, most gaps are " << median
           << " mm";
        throw InputError(where, os.str());
      }
    }
    pitchMm = (slices.back().along - slices.front().along) / double(slices.size() - 1);
    // Positions are decimal strings; drop the subtraction's binary noise (1e-9 mm grid).
    pitchMm = std::round(pitchMm * 1e9) / 1e9;
  }

  auto gdcmIo = itk::GDCMImageIO::New();
  auto reader = itk::ImageSeriesReader<FloatImage>::New();
  reader->SetImageIO(gdcmIo);
  std::vector<std::string> names;
  for (const auto& s : slices) {
    names.push_back(s.file);
  }
  detail::checkDicomSlices(names);
  reader->SetFileNames(names);
  try {
    reader->Update();
  } catch (const itk::ExceptionObject& e) {
    throw InputError(where, std::string("cannot read DICOM pixel data (truncated, corrupted or an "
                                        "unsupported transfer syntax?): ") +
                                firstLine(e), e.what());
  }
  FloatImage::Pointer image = reader->GetOutput();
  Grid g = gridOf(*image);
  // Geometry from the slice positions themselves, not from the reader's two-slice estimate.
  g.originMm = slices.front().positionMm;
  g.spacingMm.z = pitchMm;
  g.direction = glm::dmat3(row, col, normal);
  if (g.size.z != int(slices.size())) {
    throw InputError(where, "slices have differing sizes; expected one consistent series");
  }
  return huFromFloatImage(*image, g, dir);
}

// ---- labels -----------------------------------------------------------------------------

using LabelImage = itk::Image<std::int32_t, 3>;

std::uint8_t toLabel(double v, const fs::path& path) {
  if (!std::isfinite(v) || v < 0.0 || v > 255.0 || v != std::floor(v)) {
    throw InputError(path.string(),
                     "label value " + std::to_string(v) + " is not an integer in 0..255");
  }
  return std::uint8_t(v);
}

std::string metaString(const itk::MetaDataDictionary& dict, const std::string& key) {
  std::string v;
  itk::ExposeMetaData<std::string>(dict, key, v);
  return v;
}

LabelMap readSegNrrd(const fs::path& path) {
  auto io = readHeader(path, Format::SegNrrd, 255);
  const unsigned layers = io->GetNumberOfComponents();
  using VecImage = itk::VectorImage<float, 3>;
  auto image = readImage<VecImage>(path, Format::SegNrrd, io.GetPointer());
  const itk::MetaDataDictionary& dict = io->GetMetaDataDictionary();

  struct Segment {
    std::string name;
    int value = 0;
    unsigned layer = 0;
  };
  std::vector<Segment> segs;
  for (int i = 0;; ++i) {
    std::string p = "Segment" + std::to_string(i) + "_";
    if (!dict.HasKey(p + "Name") && !dict.HasKey(p + "LabelValue")) {
      break;
    }
    Segment s;
    s.name = metaString(dict, p + "Name");
    const std::string value = metaString(dict, p + "LabelValue");
    const std::string layer = metaString(dict, p + "Layer");
    try {
      s.value = value.empty() ? i + 1 : std::stoi(value);
      s.layer = layer.empty() ? 0U : unsigned(std::stoul(layer));
    } catch (const std::exception&) {
      std::string msg = p;
      msg.append("LabelValue/Layer: expected integers, got \"").append(value).append("\", \"").append(layer).append("\"");
      throw InputError(path.string(), msg);
    }
    if (s.value < 1 || s.value > 255) {
      throw InputError(path.string(), p.append("LabelValue: expected 1..255, got ").append(value));
    }
    if (s.layer >= layers) {
      throw InputError(path.string(), p.append("Layer: ")
                                          .append(layer)
                                          .append(" but the file has ")
                                          .append(std::to_string(layers))
                                          .append(" layer(s)"));
    }
    segs.push_back(s);
  }

  Grid g = gridOf(*image);
  g.validate(path.string().c_str());
  const std::size_t n = g.voxelCount();
  const float* buf = image->GetBufferPointer();
  std::vector<std::uint8_t> flat(n, 0);
  LabelMap out;
  if (segs.empty()) {
    if (layers != 1) {
      throw InputError(path.string(), "several layers but no Segment<N>_* header fields");
    }
    for (std::size_t v = 0; v < n; ++v) {
      flat[v] = toLabel(double(buf[v]), path);
    }
  } else {
    std::set<int> values;
    for (const auto& s : segs) {
      values.insert(s.value);
    }
    const bool renumber = values.size() != segs.size();  // layers reuse label values
    for (std::size_t si = 0; si < segs.size(); ++si) {
      const int outValue = renumber ? int(si) + 1 : segs[si].value;
      out.names[outValue] = segs[si].name;
      for (std::size_t v = 0; v < n; ++v) {
        if (buf[v * layers + segs[si].layer] == float(segs[si].value)) {
          flat[v] = std::uint8_t(outValue);
        }
      }
    }
  }
  out.labels = LabelVolume(g, std::move(flat));
  return out;
}

template <class T, class ImageT>
void writeTyped(const fs::path& path, const Volume<T>& volume) {
  const std::string where = path.string();
  volume.grid().validate(where.c_str());
  const std::string name = lower(path.filename().string());
  itk::ImageIOBase::Pointer io;
  std::string ext;
  if (endsWith(name, ".nrrd")) {
    io = itk::NrrdImageIO::New().GetPointer();
    ext = ".nrrd";
  } else if (endsWith(name, ".nii.gz")) {
    io = itk::NiftiImageIO::New().GetPointer();
    ext = ".nii.gz";
  } else if (endsWith(name, ".nii")) {
    io = itk::NiftiImageIO::New().GetPointer();
    ext = ".nii";
  } else {
    throw InputError(where, "cannot write this format; expected .nrrd, .nii or .nii.gz");
  }
  std::error_code dirEc;
  if (!fs::is_directory(path.parent_path().empty() ? fs::path(".") : path.parent_path(), dirEc)) {
    throw InputError(where,
                     "cannot write: folder " + path.parent_path().string() + " does not exist");
  }
  auto image = ImageT::New();
  setGeometry(*image, volume.grid());
  image->Allocate();
  std::copy(volume.values().begin(), volume.values().end(), image->GetBufferPointer());

  static std::atomic<unsigned> counter{0};
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  const fs::path tmp = dir / ("." + path.filename().string() + ".tmp-" +
                              std::to_string(::getpid()) + "-" + std::to_string(counter++) + ext);
  auto writer = itk::ImageFileWriter<ImageT>::New();
  writer->SetImageIO(io);
  writer->SetFileName(tmp.string());
  writer->SetInput(image);
  writer->SetUseCompression(ext != ".nii");
  try {
    writer->Update();
  } catch (const itk::ExceptionObject& e) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(where, std::string("cannot write: ") + firstLine(e), e.what());
  }
  std::error_code ec;
  if (!fs::exists(tmp, ec)) {  // ITK's NIfTI writer reports a failed open on stderr only
    throw InputError(where, "cannot write: no file could be created in " + dir.string());
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(where, "cannot move the written file into place: " + ec.message());
  }
}

}  // namespace

HuVolume readCt(const fs::path& path, const CtReadOptions& opt) {
  requireFileOrFolder(path);
  const Format f = formatOf(path);
  switch (f) {
    case Format::Dicom:
      return readDicomFolder(path, opt);
    case Format::Inv3:
      return detail::readInv3(path);
    case Format::SegNrrd:
      throw InputError(path.string(), "a Slicer segmentation is a label map, not a CT");
    default:
      break;
  }
  auto io = readHeader(path, f);
  auto image = readImage<FloatImage>(path, f, io.GetPointer());
  return huFromFloatImage(*image, gridOf(*image), path);
}

LabelMap readLabels(const fs::path& path, const Grid& ctGrid, const LabelReadOptions& opt) {
  requireFileOrFolder(path);
  if (const fs::path seg = detail::findDicomSeg(path); !seg.empty()) {
    return detail::readDicomSeg(seg, ctGrid, opt);  // on the CT grid itself, never resampled
  }
  LabelMap m = readLabels(path);
  m.labels = resampleNearest(m.labels, ctGrid, path.string());
  return m;
}

LabelMap readLabels(const fs::path& path) {
  requireFileOrFolder(path);
  const Format f = formatOf(path);
  if (!detail::findDicomSeg(path).empty()) {
    throw InputError(path.string(), "a DICOM SEG is read onto its CT's grid; give the CT");
  }
  if (f == Format::Dicom || f == Format::Inv3) {
    throw InputError(path.string(), std::string(formatName(f)) +
                                        (f == Format::Dicom ? " folder holds no DICOM SEG file"
                                                            : " label maps are not supported") +
                                        "; expected DICOM SEG, NIfTI, NRRD, .seg.nrrd or "
                                        "MetaImage");
  }
  if (f == Format::SegNrrd) {
    return readSegNrrd(path);
  }
  auto io = readHeader(path, f);
  auto image = readImage<itk::Image<double, 3>>(path, f, io.GetPointer());
  const Grid g = gridOf(*image);
  g.validate(path.string().c_str());
  std::vector<std::uint8_t> v(g.voxelCount());
  const double* buf = image->GetBufferPointer();
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] = toLabel(buf[i], path);
  }
  LabelMap out;
  out.labels = LabelVolume(g, std::move(v));
  return out;
}

void writeVolume(const fs::path& path, const Volume<std::uint8_t>& volume) {
  writeTyped<std::uint8_t, itk::Image<std::uint8_t, 3>>(path, volume);
}
void writeVolume(const fs::path& path, const Volume<std::int16_t>& volume) {
  writeTyped<std::int16_t, itk::Image<std::int16_t, 3>>(path, volume);
}
void writeVolume(const fs::path& path, const Volume<float>& volume) {
  writeTyped<float, itk::Image<float, 3>>(path, volume);
}

}  // namespace ablate::io
