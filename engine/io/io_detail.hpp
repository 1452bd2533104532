#pragma once
// Internal to engine/io: readers that do not go through ITK, and the checks that run before
// ITK sees a file (ITK aborts on a NaN sform, spins on a negative NDims, pads short data).
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "ablate/io.hpp"
#include "ablate/tissue.hpp"

namespace ablate::io::detail {

// Limits on what a header may make the checks read (stated in scenarios/README.md).
struct HeaderPolicy {
  std::size_t maxHeaderBytes = 1U << 20;   // a MetaImage/NRRD header, up to its data
  std::size_t maxDataFiles = 100000;       // files in a LIST or a %d pattern
  long long maxDimension = 1LL << 31;      // voxels along one axis
};
constexpr HeaderPolicy kPolicy{};

// InputError(where, "FIELD: expected finite numbers, got ...") for a non-finite value.
void requireFinite(const std::vector<double>& v, const std::string& where,
                   const std::string& field);
// A 3x3 (row-major) matrix is invertible: |det| not tiny against the product of its row norms.
bool invertible3(const std::array<double, 9>& m);
// InVesalius project (.inv3): a gzip tar with main.plist and raw int16 matrix.dat.
HuVolume readInv3(const std::filesystem::path& path);

// NIfTI-1/2, plain or gzip: the stream is intact, holds vox_offset + every voxel's bytes, and
// the header's geometry (pixdim, qform, sform) is finite with an invertible sform.
void checkNiftiFile(const std::filesystem::path& path);

// What a MetaImage header says about where its voxels are.
struct MetaHeader {
  std::vector<std::filesystem::path> dataFiles;  // LOCAL: the header file itself
  bool local = false;
  bool compressed = false;
  std::uint64_t localOffset = 0;  // LOCAL: bytes of header before the data
  long long headerSize = 0;       // external files: HeaderSize bytes skipped in each
};
// MetaImage header read before MetaIO: NDims 2 or 3, DimSize positive, finite geometry, data
// files present and regular. InputError naming the file and the field otherwise.
MetaHeader checkMetaHeader(const std::filesystem::path& path);
// The data the header names holds at least `needBytes` (compressed: inflates completely).
void checkMetaData(const std::filesystem::path& path, const MetaHeader& header,
                   std::uint64_t needBytes);
// NRRD (.nrrd or .nhdr with its data files): data files regular (call with 0 before ITK reads
// the header, which opens them) and holding at least `needBytes`.
void checkNrrdData(const std::filesystem::path& path, std::uint64_t needBytes);

// A DICOM Part 10 file (one with "DICM" at byte 128) is not cut inside its file meta
// information, where GDCM asserts instead of failing.
void checkDicomMeta(const std::string& file, std::uint64_t fileBytes);
// DICOM SEG (dicom_seg_read.cpp, DCMTK). `path` as a DICOM SEG file: the path itself when it is
// a regular `.dcm` file or one with the DICOM preamble, the one SEG file in it when it is a
// folder; "" when it is neither. InputError when a folder holds several SEG files.
std::filesystem::path findDicomSeg(const std::filesystem::path& path);
// readLabels for a DICOM SEG file (found by findDicomSeg).
LabelMap readDicomSeg(const std::filesystem::path& file, const Grid& ctGrid,
                      const LabelReadOptions& opt);

// Each slice file of a DICOM series parses and holds Rows x Columns x samples x bits of pixel
// data (uncompressed transfer syntaxes); the error names the file and the slice.
void checkDicomSlices(const std::vector<std::string>& files);
}  // namespace ablate::io::detail
