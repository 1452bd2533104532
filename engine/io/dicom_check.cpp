// Each slice of a DICOM series checked before ITK's series reader, which drops nothing but
// pads a short slice: a truncated or short slice is an error naming its file and position.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include <gdcmAttribute.h>
#include <gdcmReader.h>

#include "ablate/error.hpp"
#include "ablate/regular_file.hpp"
#include "io_detail.hpp"

namespace ablate::io::detail {

namespace {
template <std::uint16_t Group, std::uint16_t Element>
unsigned attribute(const gdcm::DataSet& ds) {
  const gdcm::Tag tag(Group, Element);
  if (!ds.FindDataElement(tag) || ds.GetDataElement(tag).IsEmpty()) {
    return 0;
  }
  gdcm::Attribute<Group, Element> a{};
  a.SetFromDataElement(ds.GetDataElement(tag));
  return unsigned(a.GetValue());
}
}  // namespace

void checkDicomSlices(const std::vector<std::string>& files) {
  const std::string count = std::to_string(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    const std::string where = files[i] + " (slice " + std::to_string(i + 1) + " of " + count +
                              " by position)";
    try {
      requireRegularFile(files[i], "DICOM slice");
    } catch (const InputError& e) {
      throw InputError(where, e.problem());
    }
    gdcm::Reader reader;
    reader.SetFileName(files[i].c_str());
    if (!reader.Read()) {
      throw InputError(where, "cannot parse as DICOM (truncated or corrupted)");
    }
    const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    const gdcm::Tag pixelTag(0x7fe0, 0x0010);
    if (!ds.FindDataElement(pixelTag)) {
      throw InputError(where, "no pixel data (truncated?)");
    }
    const gdcm::ByteValue* bytes = ds.GetDataElement(pixelTag).GetByteValue();
    if (bytes == nullptr) {
      continue;  // encapsulated (compressed) pixel data: GDCM's decoder checks the frame
    }
    const unsigned rows = attribute<0x0028, 0x0010>(ds);
    const unsigned cols = attribute<0x0028, 0x0011>(ds);
    const unsigned bits = attribute<0x0028, 0x0100>(ds);
    const unsigned samples = std::max(1U, attribute<0x0028, 0x0002>(ds));
    if (rows == 0 || cols == 0 || bits == 0 || bits % 8 != 0) {
      throw InputError(where, "Rows, Columns or BitsAllocated missing or not a whole byte count");
    }
    const std::uint64_t need = std::uint64_t(rows) * cols * samples * (bits / 8);
    if (bytes->GetLength() < need) {
      throw InputError(where, "pixel data holds " + std::to_string(bytes->GetLength()) +
                                  " bytes; Rows x Columns (" + std::to_string(rows) + " x " +
                                  std::to_string(cols) + ") x " + std::to_string(samples) +
                                  " sample(s) x " + std::to_string(bits / 8) +
                                  " byte(s) needs " + std::to_string(need) +
                                  " (truncated, or Rows/Columns larger than the data)");
    }
  }
}

}  // namespace ablate::io::detail
