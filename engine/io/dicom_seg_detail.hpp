#pragma once
// Internal to engine/io: what the DICOM SEG reader and writer (DCMTK) share. DCMTK types stay
// in engine/io's sources, like ITK's.
#include <filesystem>
#include <memory>
#include <string>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>

#include "io_detail.hpp"

namespace ablate::io::detail {

inline constexpr const char* kSegSopClassUid = "1.2.840.10008.5.1.4.1.1.66.4";

// DCMTK logs to stderr by default and may quote header contents: silenced once, here.
void quietDcmtk();
// A DICOM file's dataset (header only when `headerOnly`: parsing stops at the pixel data).
// InputError naming the file when it does not parse (truncated or corrupted).
std::unique_ptr<DcmFileFormat> loadDicom(const std::filesystem::path& file, bool headerOnly);
// A string attribute of `item`, trimmed; "" when absent.
std::string dicomString(DcmItem& item, const DcmTagKey& tag);

}  // namespace ablate::io::detail
