// Readers never invent data (issue 19, class 1 and 2): each corrupt image below is made at run
// time and must give one InputError line naming the file (and the slice or header field),
// never a crash, a hang, padding, or uninitialised voxels.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <gdcmAttribute.h>
#include <gdcmReader.h>
#include <gdcmWriter.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "dicom_fixture.hpp"

namespace fs = std::filesystem;
using ablate::Grid;
using ablate::InputError;
using ::testing::AnyOf;
using ::testing::HasSubstr;
using ::testing::Not;

namespace {

fs::path dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("ablate_corrupt_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string ctError(const fs::path& p) {
  try {
    (void)ablate::io::readCt(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string labelsError(const fs::path& p) {
  try {
    (void)ablate::io::readLabels(p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// One line, starting with the file, and none of ITK's object addresses.
void expectOneLineNaming(const std::string& e, const fs::path& file) {
  EXPECT_THAT(e, HasSubstr(file.string()));
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_THAT(e, Not(HasSubstr("(0x"))) << e;
  EXPECT_NE(e, "(no error)");
}

Grid smallGrid() {
  Grid g;
  g.size = {4, 3, 2};
  g.spacingMm = {1.0, 1.5, 2.0};
  g.originMm = {-3.0, 2.0, 1.0};
  return g;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void spit(const fs::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

// A valid float NIfTI-1 written by the library, then patched at byte `offset`.
template <class T>
fs::path patchedNifti(const std::string& name, std::size_t offset, T value) {
  const fs::path p = dir() / name;
  ablate::Volume<float> v(smallGrid(), 7.0F);
  ablate::io::writeVolume(p, v);
  std::string bytes = slurp(p);
  std::memcpy(bytes.data() + offset, &value, sizeof value);
  spit(p, bytes);
  return p;
}

void gzipFile(const fs::path& in, const fs::path& out) {
  const std::string bytes = slurp(in);
  gzFile f = gzopen(out.string().c_str(), "wb");
  gzwrite(f, bytes.data(), unsigned(bytes.size()));
  gzclose(f);
}

// NIfTI-1 header offsets (nifti1.h).
constexpr std::size_t kPixdim1 = 80, kQformCode = 252, kSformCode = 254, kQoffsetX = 268,
                      kSrowX = 280, kSrowZ = 312;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void writeMha(const fs::path& p, const std::string& header, const std::string& data = "") {
  spit(p, header + data);
}
const std::string kMhaHead =
    "ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementSpacing = 1 1 1\n"
    "ElementType = MET_SHORT\n";

}  // namespace

// Class 2: NaN or singular geometry in a NIfTI header is an error, before ITK's vnl aborts.
TEST(CorruptImages, NiftiWithNonFiniteOrSingularGeometryIsOneError) {
  const fs::path sformNan = patchedNifti("sform_nan.nii", kSrowX, kNaN);
  {  // the attack: sform_code 1 and a NaN in srow_x
    std::string b = slurp(sformNan);
    const std::int16_t one = 1;
    std::memcpy(b.data() + kSformCode, &one, 2);
    spit(sformNan, b);
  }
  std::string e = ctError(sformNan);
  expectOneLineNaming(e, sformNan);
  EXPECT_THAT(e, HasSubstr("sform"));

  // The same file gzip-compressed, and read as labels.
  const fs::path gz = dir() / "sform_nan.nii.gz";
  gzipFile(sformNan, gz);
  EXPECT_THAT(ctError(gz), HasSubstr(gz.string() + ": sform (srow_x/y/z): expected finite"));
  EXPECT_THAT(labelsError(sformNan), HasSubstr("sform"));

  // A singular sform (srow_z all zero).
  const fs::path singular = patchedNifti("sform_singular.nii", kSrowZ, std::array<float, 3>{});
  {
    std::string b = slurp(singular);
    const std::int16_t one = 1;
    std::memcpy(b.data() + kSformCode, &one, 2);
    spit(singular, b);
  }
  EXPECT_THAT(ctError(singular), HasSubstr(singular.string() + ": sform (srow_x/y/z): expected an "
                                                              "invertible 3x3 matrix"));

  // NaN spacing, and an infinite qoffset under qform_code 1.
  const fs::path pixNan = patchedNifti("pixdim_nan.nii", kPixdim1, kNaN);
  EXPECT_THAT(ctError(pixNan), HasSubstr(pixNan.string() + ": pixdim: expected finite"));
  const fs::path qInf = patchedNifti("qoffset_inf.nii", kQoffsetX,
                                     std::numeric_limits<float>::infinity());
  {
    std::string b = slurp(qInf);
    const std::int16_t one = 1;
    std::memcpy(b.data() + kQformCode, &one, 2);
    spit(qInf, b);
  }
  EXPECT_THAT(ctError(qInf), HasSubstr(qInf.string() + ": qform"));
}

// Class 1: NaN and inf voxels in NIfTI are refused, as the NRRD reader refuses them.
TEST(CorruptImages, NonFiniteNiftiVoxelsAreRejectedLikeNrrd) {
  for (const float bad : {kNaN, std::numeric_limits<float>::infinity(), -kNaN}) {
    for (const char* ext : {".nii", ".nii.gz", ".nrrd"}) {
      const fs::path p = dir() / (std::string("nan_voxel") + ext);
      ablate::Volume<float> v(smallGrid(), 10.0F);
      v.at(1, 2, 1) = bad;
      ablate::io::writeVolume(p, v);
      const std::string e = ctError(p);
      expectOneLineNaming(e, p);
      EXPECT_THAT(e, HasSubstr("non-finite")) << ext;
      const std::string l = labelsError(p);
      expectOneLineNaming(l, p);
      EXPECT_THAT(l, AnyOf(HasSubstr("non-finite"), HasSubstr("label value nan"),
                           HasSubstr("label value inf"), HasSubstr("label value -nan")))
          << ext;
    }
  }
}

// Class 1: a MetaImage whose ElementDataFile = LIST (or a pattern) names missing, short or
// non-regular files is an error, never uninitialised voxels.
TEST(CorruptImages, MetaImageListWithMissingOrShortFilesIsOneError) {
  const fs::path d = dir() / "list";
  fs::create_directories(d);
  const std::string slice(4 * 3 * 2, '\1');  // one 4x3 slice of int16
  const fs::path hdr = d / "list.mhd";

  writeMha(hdr, kMhaHead + "ElementDataFile = LIST\ns0.raw\ns1.raw\n");
  std::string e = ctError(hdr);
  expectOneLineNaming(e, hdr);
  EXPECT_THAT(e, HasSubstr("data file " + (d / "s0.raw").string() + ": file not found"));

  spit(d / "s0.raw", slice);  // the first present, the second still missing
  EXPECT_THAT(ctError(hdr), HasSubstr("data file " + (d / "s1.raw").string() + ": file not found"));

  spit(d / "s1.raw", slice.substr(0, 10));  // present but short
  EXPECT_THAT(ctError(hdr), HasSubstr(hdr.string() + ": cannot read MetaImage: truncated, 34 "
                                                     "bytes of 48 expected in 2 data files"));

  spit(d / "s1.raw", slice);  // complete: reads
  EXPECT_EQ(ablate::io::readCt(hdr).grid().size, glm::ivec3(4, 3, 2));

  fs::remove(d / "s1.raw");
  fs::create_directories(d / "s1.raw");  // a folder where a data file should be
  EXPECT_THAT(ctError(hdr), HasSubstr((d / "s1.raw").string() + ": is a folder"));

  const fs::path pattern = d / "pattern.mhd";
  writeMha(pattern, kMhaHead + "ElementDataFile = p%03d.raw 1 2 1\n");
  spit(d / "p001.raw", slice);
  EXPECT_THAT(ctError(pattern), HasSubstr("data file " + (d / "p002.raw").string() +
                                          ": file not found"));
  writeMha(pattern, kMhaHead + "ElementDataFile = p%s%n.raw 1 2 1\n");  // not a %d pattern
  EXPECT_THAT(ctError(pattern), HasSubstr("expected one %d or %0Nd"));
}

// Class 4: NDims = -3 (and other impossible sizes) is an error at once, not a spin.
TEST(CorruptImages, MetaImageImpossibleDimensionsAreOneError) {
  const fs::path p = dir() / "ndims.mha";
  for (const std::string nd : {"-3", "0", "1", "4", "abc", "3.5"}) {
    writeMha(p, "ObjectType = Image\nNDims = " + nd +
                    "\nDimSize = 4 3 2\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
             std::string(48, '\0'));
    const std::string e = ctError(p);
    expectOneLineNaming(e, p);
    EXPECT_THAT(e, HasSubstr("header field NDims = " + nd + ": expected 2 or 3")) << nd;
  }
  for (const std::string ds : {"4 -3 2", "4 3", "4 3 2 1", "4 3 1e30", "4 nan 2"}) {
    writeMha(p, "NDims = 3\nDimSize = " + ds + "\nElementType = MET_SHORT\nElementDataFile = LOCAL\n",
             std::string(48, '\0'));
    EXPECT_THAT(ctError(p), HasSubstr(p.string() + ": header field DimSize")) << ds;
  }
  writeMha(p, kMhaHead + "TransformMatrix = 1 0 0 0 nan 0 0 0 1\nElementDataFile = LOCAL\n",
           std::string(48, '\0'));
  EXPECT_THAT(ctError(p), HasSubstr(p.string() + ": header field TransformMatrix: expected finite"));
  writeMha(p, kMhaHead + "TransformMatrix = 1 0 0 1 0 0 0 0 1\nElementDataFile = LOCAL\n",
           std::string(48, '\0'));
  EXPECT_THAT(ctError(p), HasSubstr("expected an invertible direction matrix"));
}

// Class 1: garbage or short compressed MetaImage data is an error, not exit 0.
TEST(CorruptImages, MetaImageGarbageCompressedDataIsOneError) {
  const fs::path p = dir() / "garbage.mha";
  auto headOf = [](std::size_t n) {
    return kMhaHead + "CompressedData = True\nCompressedDataSize = " + std::to_string(n) +
           "\nElementDataFile = LOCAL\n";
  };
  std::string head = headOf(200);
  std::string garbage(200, '\0');
  for (std::size_t i = 0; i < garbage.size(); ++i) {
    garbage[i] = char((i * 7919U) % 251U);
  }
  writeMha(p, head, garbage);
  std::string e = ctError(p);
  expectOneLineNaming(e, p);
  EXPECT_THAT(e, HasSubstr("compressed data in " + p.string() + " is corrupted or truncated"));

  // A valid zlib stream that is cut short, and one that is complete but too small.
  const std::string raw(48, '\2');
  uLongf n = compressBound(uLong(raw.size()));
  std::string z(n, '\0');
  compress(reinterpret_cast<Bytef*>(z.data()), &n, reinterpret_cast<const Bytef*>(raw.data()),
           uLong(raw.size()));
  z.resize(n);
  writeMha(p, headOf(z.size() / 2), z.substr(0, z.size() / 2));
  EXPECT_THAT(ctError(p), HasSubstr("is corrupted or truncated"));
  uLongf m = compressBound(10);
  std::string small(m, '\0');
  compress(reinterpret_cast<Bytef*>(small.data()), &m, reinterpret_cast<const Bytef*>(raw.data()),
           10);
  small.resize(m);
  writeMha(p, headOf(small.size()), small);
  EXPECT_THAT(ctError(p), HasSubstr(p.string() + ": cannot read MetaImage: truncated, 10 bytes of "
                                                 "48 expected"));
  writeMha(p, kMhaHead + "CompressedData = True\nElementDataFile = LOCAL\n", z);
  EXPECT_THAT(ctError(p), HasSubstr("without CompressedDataSize"));  // MetaIO reads zeros
  writeMha(p, headOf(z.size()), z);  // the intact stream reads
  EXPECT_EQ(ablate::io::readCt(p).at(3, 2, 1), 0x0202);
}

// Class 1: a truncated DICOM slice, or Rows larger than the pixel data, is an error naming the
// file and the slice, never a dropped slice or −1024 padding.
TEST(CorruptImages, TruncatedOrShortDicomSliceNamesFileAndSlice) {
  using ablate::testing::SeriesSpec;
  const fs::path d = dir() / "dicom";
  const SeriesSpec spec;
  auto fresh = [&] {
    fs::remove_all(d);
    ablate::testing::writeSeries(d, spec);
  };
  std::vector<fs::path> files;
  fresh();
  for (const auto& e : fs::directory_iterator(d)) {
    files.push_back(e.path());
  }
  ASSERT_EQ(files.size(), spec.zMm.size());

  // Cut inside the pixel data, near the start of the file, and to a few bytes past the preamble.
  for (const double keep : {0.9, 0.5, 0.15}) {
    fresh();
    const fs::path victim = files[1];
    fs::resize_file(victim, std::uintmax_t(double(fs::file_size(victim)) * keep));
    const std::string e = ctError(d);
    expectOneLineNaming(e, victim);  // cut before its position tag, the file alone is named
    if (keep > 0.8) {
      EXPECT_THAT(e, HasSubstr(victim.string() + " (slice"));
    }
  }
  fresh();
  fs::resize_file(files[2], 140);  // the preamble, "DICM" and a few bytes
  expectOneLineNaming(ctError(d), files[2]);

  // Rows larger than the data: the file is intact, the header claims 2 rows more.
  fresh();
  {
    gdcm::Reader r;
    r.SetFileName(files[0].c_str());
    ASSERT_TRUE(r.Read());
    gdcm::Attribute<0x0028, 0x0010> rows{std::uint16_t(spec.ny + 2)};
    r.GetFile().GetDataSet().Replace(rows.GetAsDataElement());
    gdcm::Writer w;
    w.SetFile(r.GetFile());
    w.SetFileName(files[0].c_str());
    ASSERT_TRUE(w.Write());
  }
  const std::string e = ctError(d);
  expectOneLineNaming(e, files[0]);
  EXPECT_THAT(e, HasSubstr("Rows x Columns (14 x 16)"));
  EXPECT_THAT(e, HasSubstr("of 4 by position)"));
  fs::remove_all(d);
}

// Class 4: a FIFO, a device, or a folder where a file is expected is refused by type before it
// is opened (each of these would block, spin or fail deep inside ITK).
TEST(CorruptImages, NonRegularFilesAreRefusedByType) {
  const fs::path fifo = dir() / "pipe.nii";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THAT(ctError(fifo), HasSubstr(fifo.string() + ": is a FIFO (named pipe)"));
  EXPECT_THAT(labelsError(fifo), HasSubstr(fifo.string() + ": is a FIFO"));
  for (const char* ext : {".mha", ".nrrd", ".inv3", ".seg.nrrd"}) {
    const fs::path f = dir() / (std::string("pipe") + ext);
    ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0);
    EXPECT_THAT(ctError(f), HasSubstr(f.string() + ": is a FIFO")) << ext;
    EXPECT_THAT(labelsError(f), HasSubstr(f.string() + ": is a FIFO")) << ext;
  }
  EXPECT_THAT(ctError("/dev/zero"), HasSubstr("/dev/zero: is a device"));
  const fs::path zeroLink = dir() / "zero.nii";
  fs::create_symlink("/dev/zero", zeroLink);
  EXPECT_THAT(ctError(zeroLink), HasSubstr(zeroLink.string() + ": is a device"));

  // A detached NRRD header whose data file is a FIFO, /dev/zero or a folder.
  const fs::path nhdr = dir() / "detached.nhdr";
  for (const std::string& data : {(dir() / "pipe.nii").string(), std::string("/dev/zero"),
                                 dir().string()}) {
    spit(nhdr, "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n"
               "endian: little\ndata file: " + data + "\n");
    const std::string e = ctError(nhdr);
    expectOneLineNaming(e, nhdr);
    EXPECT_THAT(e, HasSubstr("data file " + data + ": is a")) << data;
  }
  // A MetaImage data file that is a FIFO.
  const fs::path mhd = dir() / "fifo_data.mhd";
  writeMha(mhd, kMhaHead + "ElementDataFile = pipe.nii\n");
  EXPECT_THAT(ctError(mhd), HasSubstr("data file " + fifo.string() + ": is a FIFO"));
  // A FIFO inside a DICOM folder.
  const fs::path dicom = dir() / "dicom_fifo";
  ablate::testing::writeSeries(dicom, {});
  ASSERT_EQ(::mkfifo((dicom / "zz_pipe").c_str(), 0600), 0);
  EXPECT_THAT(ctError(dicom), HasSubstr((dicom / "zz_pipe").string() + ": is a FIFO"));
}
