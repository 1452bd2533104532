// Each slice of a DICOM series checked before ITK's series reader, which drops nothing but
// pads a short slice: a truncated or short slice is an error naming its file and position.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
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
// Bytes present in `file` after the header of the (7fe0,0010) element that declares
// `declared` bytes: the tag, then "OW"/"OB", 2 reserved bytes and a 4-byte length (explicit
// VR), or the 4-byte length alone (implicit VR).
std::uint64_t pixelBytesInFile(const std::string& file, std::uint64_t declared) {
  std::ifstream in(file, std::ios::binary);
  const std::string data{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const std::string tag("\xE0\x7F\x10\x00", 4);
  auto u32 = [&](std::size_t at) {
    std::uint64_t v = 0;
    for (std::size_t b = 0; b < 4; ++b) {
      v |= std::uint64_t(static_cast<unsigned char>(data[at + b])) << (8 * b);
    }
    return v;
  };
  for (std::size_t at = data.find(tag); at != std::string::npos; at = data.find(tag, at + 1)) {
    const bool explicitVr = at + 12 <= data.size() &&
                            (data.compare(at + 4, 2, "OW") == 0 || data.compare(at + 4, 2, "OB") == 0);
    const std::size_t start = at + (explicitVr ? 12 : 8);
    if (start <= data.size() && u32(start - 4) == declared) {
      return data.size() - start;
    }
  }
  return declared;  // not found as written (another byte order): trust the parsed length
}

}  // namespace

void checkDicomMeta(const std::string& file, std::uint64_t fileBytes) {
  std::ifstream in(file, std::ios::binary);
  std::array<unsigned char, 144> head{};
  in.read(reinterpret_cast<char*>(head.data()), head.size());
  const auto got = std::size_t(in.gcount());
  if (got < 132 || std::memcmp(head.data() + 128, "DICM", 4) != 0) {
    return;  // not a DICOM Part 10 file
  }
  if (got < 144) {
    throw InputError(file, "truncated DICOM file (" + std::to_string(fileBytes) + " bytes)");
  }
  // (0002,0000) UL: the length of the file meta information that follows it.
  const bool groupLength = head[132] == 2 && head[133] == 0 && head[134] == 0 && head[135] == 0 &&
                           head[136] == 'U' && head[137] == 'L';
  const std::uint64_t length = std::uint64_t(head[140]) | std::uint64_t(head[141]) << 8 |
                               std::uint64_t(head[142]) << 16 | std::uint64_t(head[143]) << 24;
  if (groupLength && fileBytes < 144 + length) {
    throw InputError(file, "truncated DICOM file: it ends inside its file meta information");
  }
}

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
    // GDCM keeps the declared length of a value cut short by the end of the file: count the
    // bytes that are really there after the pixel data element's header.
    const std::uint64_t present = pixelBytesInFile(files[i], bytes->GetLength());
    if (present < need) {
      throw InputError(where, "truncated: pixel data holds " + std::to_string(present) +
                                  " of the " + std::to_string(need) + " bytes Rows x Columns (" +
                                  std::to_string(rows) + " x " + std::to_string(cols) +
                                  ") needs");
    }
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
