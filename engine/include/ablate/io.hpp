#pragma once
// Medical image IO: CT volumes and label maps in, result volumes out, with exact geometry
// (origin, spacing, direction; world in LPS mm as DICOM and ITK place images).
// No ITK type appears here: ITK stays inside engine/io's sources.
//
// Formats by path: a folder is a DICOM series; `.nii`, `.nii.gz` NIfTI; `.nrrd`, `.nhdr` NRRD;
// `.mha`, `.mhd` MetaImage; `.inv3` InVesalius project (CT only); `.seg.nrrd` 3D Slicer
// segmentation (labels only). Every bad input throws InputError naming the file and problem.
// Privacy: nothing read from a file's metadata (DICOM patient name, ID, birth date, accession
// number, ...) is kept; readers return voxels and geometry only.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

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

// Reads a label map and resamples it onto `ctGrid` by nearest neighbour through world
// coordinates (voxels outside the file's grid get 0). Label values must lie in 0..255.
// Slicer `.seg.nrrd`: names and values from the SegmentN_* header fields; several layers are
// flattened (later segments win where they overlap; values renumbered 1..N if layers reuse
// values). Throws InputError when the grids do not overlap.
LabelMap readLabels(const std::filesystem::path& path, const Grid& ctGrid);
// The same on the file's own grid (no resampling).
LabelMap readLabels(const std::filesystem::path& path);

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
