#pragma once
// Internal to engine/io: what the DICOM SEG reader and writer (DCMTK) share. DCMTK types stay
// in engine/io's sources, like ITK's.
#include <filesystem>
#include <memory>
#include <string>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>

#include "ablate/io.hpp"

namespace ablate::io::detail {

inline constexpr const char* kSegSopClassUid = "1.2.840.10008.5.1.4.1.1.66.4";

// DCMTK logs to stderr by default and may quote header contents: silenced once, here.
void quietDcmtk();
// A DICOM file's dataset (header only when `headerOnly`: parsing stops at the pixel data).
// InputError naming the file when it does not parse (truncated or corrupted).
std::unique_ptr<DcmFileFormat> loadDicom(const std::filesystem::path& file, bool headerOnly);
// A string attribute of `item`, trimmed; "" when absent.
std::string dicomString(DcmItem& item, const DcmTagKey& tag);
// `path` as a DICOM SEG file: the path itself when it is a regular file with the DICOM
// preamble, the one SEG file in it when it is a folder; "" when it is neither. InputError when
// a folder holds several SEG files.
std::filesystem::path findDicomSeg(const std::filesystem::path& path);
// readLabels for a DICOM SEG file (found by findDicomSeg).
LabelMap readDicomSeg(const std::filesystem::path& file, const Grid& ctGrid,
                      const LabelReadOptions& opt);

}  // namespace ablate::io::detail
