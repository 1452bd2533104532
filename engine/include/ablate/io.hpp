#pragma once
// Medical image IO: CT volumes and label maps in, result volumes out, with exact geometry
// (origin, spacing, direction; world in LPS mm as DICOM and ITK place images).
// No ITK type appears here: ITK stays inside engine/io's sources.
//
// Formats by path: a folder is a DICOM series; `.nii`, `.nii.gz` NIfTI; `.nrrd`, `.nhdr` NRRD;
// `.mha`, `.mhd` MetaImage; `.inv3` InVesalius project (CT only); `.seg.nrrd` 3D Slicer
// segmentation and DICOM SEG (labels only; a `.dcm` file or one with the DICOM preamble, or a
// folder holding one). Every bad input throws InputError naming the file and problem.
// Privacy: nothing read from a file's metadata (DICOM patient name, ID, birth date, accession
// number, ...) is kept; readers return voxels and geometry only. The one exception is
// writeDicomSeg, whose SEG copies the patient and study attributes its CT series has (and no
// others), so that it files with that series.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "ablate/tissue.hpp"
#include "ablate/volume.hpp"

namespace ablate::io {

struct CtReadOptions {
  std::string seriesUid;  // DICOM folder with several series: the SeriesInstanceUID to load
  // DICOM slice spacing may vary by this fraction of the median before it counts as uneven.
  double sliceSpacingTolerance = 0.01;
};

// CT numbers in HU (DICOM rescale applied; float data rounded to the nearest int16).
HuVolume readCt(const std::filesystem::path& path, const CtReadOptions& opt = {});

struct LabelMap {
  LabelVolume labels;                // on the grid passed to readLabels
  std::map<int, std::string> names;  // label value -> name, where the file names them
};

struct LabelReadOptions {
  // DICOM SEG only: the CT's FrameOfReferenceUID (ctFrameOfReference), which the SEG must
  // carry too. Empty (a CT that is not DICOM): the SEG is matched by geometry alone.
  std::string frameOfReferenceUid;
};

// Reads a label map and resamples it onto `ctGrid` by nearest neighbour through world
// coordinates (voxels outside the file's grid get 0). Label values must lie in 0..255.
// Slicer `.seg.nrrd`: names and values from the SegmentN_* header fields; several layers are
// flattened (later segments win where they overlap; values renumbered 1..N if layers reuse
// values). Throws InputError when the grids do not overlap.
// DICOM SEG (binary, at most 255 segments): label value = SegmentNumber, name = SegmentLabel.
// Not resampled: its frames must lie on `ctGrid` (same Rows, Columns, PixelSpacing and
// ImageOrientationPatient; each frame's ImagePositionPatient on one of the CT's slices, within
// the tolerances in SegMatchPolicy), so sparse frames land on their own slices and slices
// without a frame get 0. Where segments overlap, the higher SegmentNumber wins.
LabelMap readLabels(const std::filesystem::path& path, const Grid& ctGrid,
                    const LabelReadOptions& opt = {});
// The same on the file's own grid (no resampling).
LabelMap readLabels(const std::filesystem::path& path);

// ---- DICOM SEG (DCMTK) --------------------------------------------------------------------

// How closely a DICOM SEG must match its CT (positions are decimal strings in both files).
struct SegMatchPolicy {
  double positionToleranceMm = 0.01;  // a frame's position against a CT slice's (in-plane and along)
  double spacingTolerance = 1e-4;     // PixelSpacing, relative
  double directionTolerance = 1e-4;   // ImageOrientationPatient cosines
};
inline constexpr SegMatchPolicy kSegMatchPolicy{};

// True when readCt reads `ctPath` as a DICOM series (a folder).
bool isDicomSeries(const std::filesystem::path& ctPath);
// The FrameOfReferenceUID of the series readCt(ctPath, opt) loads; "" when `ctPath` is not a
// DICOM series or its slices carry none.
std::string ctFrameOfReference(const std::filesystem::path& ctPath, const CtReadOptions& opt = {});
// One segment (1-based SegmentNumber) of a DICOM SEG as a 0/1 mask on `ctGrid`, matched as in
// readLabels; unlike readLabels it keeps voxels another segment overlaps.
LabelVolume readDicomSegment(const std::filesystem::path& path, const Grid& ctGrid,
                             int segmentNumber, const LabelReadOptions& opt = {});

enum class SegmentKind { AblationZone, Tumour };  // sets the segment's coded category and type
struct SegmentSpec {
  std::string label;                 // SegmentLabel
  SegmentKind kind = SegmentKind::AblationZone;
  const Volume<std::uint8_t>* mask;  // non-zero = inside; on the CT series' grid
};
// Writes a binary DICOM SEG of `segments` (numbered 1..N in order) for the CT series
// readCt(ctSeries, ctOpt) loads: it references that series (Referenced Series Sequence, each
// frame's source slice), shares its FrameOfReferenceUID, copies the patient and study attributes
// the series has (no others), and holds one frame per slice a segment has voxels in (one empty
// frame for an empty segment). It is read back with readDicomSegment and compared voxel for
// voxel before it is renamed into place. InputError names `path` or the series on failure.
void writeDicomSeg(const std::filesystem::path& path, const std::filesystem::path& ctSeries,
                   const CtReadOptions& ctOpt, const std::vector<SegmentSpec>& segments);

// Nearest-neighbour resampling of `src` onto `target` through world coordinates.
// `where` names the source in the error thrown when the grids do not overlap.
LabelVolume resampleNearest(const LabelVolume& src, const Grid& target, const std::string& where);

// Writes NRRD (`.nrrd`, gzip) or NIfTI (`.nii`, `.nii.gz`) by extension with the volume's
// exact geometry, atomically (a temporary file in the same folder, then a rename).
// NIfTI stores geometry in float32: values exact in float survive a round trip exactly.
void writeVolume(const std::filesystem::path& path, const Volume<std::uint8_t>& volume);
void writeVolume(const std::filesystem::path& path, const Volume<std::int16_t>& volume);
void writeVolume(const std::filesystem::path& path, const Volume<float>& volume);

}  // namespace ablate::io
