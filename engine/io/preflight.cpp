// Checks that run before ITK reads a MetaImage or NRRD file. ITK pads short data with whatever
// the buffer held and MetaIO spins on NDims = -3; each of those is an InputError here, naming
// the file and what was expected, before anything is allocated.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <istream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <zlib.h>

#include "ablate/error.hpp"
#include "ablate/regular_file.hpp"
#include "io_detail.hpp"

namespace ablate::io::detail {
namespace fs = std::filesystem;

namespace {


std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) {
    ++b;
  }
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) {
    --e;
  }
  return s.substr(b, e - b);
}

// Every whitespace-separated token of `text` as a double (NaN and inf parse, then fail the
// finiteness checks); InputError at `where` for a token that is not a number.
std::vector<double> numbersOf(const std::string& text, const std::string& where,
                              const std::string& field) {
  std::istringstream is(text);
  std::vector<double> out;
  std::string tok;
  while (is >> tok) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') {
      throw InputError(where, field + ": \"" + tok + "\" is not a number");
    }
    out.push_back(v);
  }
  return out;
}

// Bytes a zlib/gzip stream inflates to; `complete` is false when it ends early or is corrupt.
std::uint64_t inflatedSize(std::istream& in, bool& complete) {
  z_stream z{};
  complete = false;
  if (inflateInit2(&z, 15 + 32) != Z_OK) {  // 15 + 32: zlib or gzip header
    return 0;
  }
  std::vector<unsigned char> inBuf(1U << 16), outBuf(1U << 16);
  std::uint64_t total = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    in.read(reinterpret_cast<char*>(inBuf.data()), std::streamsize(inBuf.size()));
    z.avail_in = unsigned(in.gcount());
    z.next_in = inBuf.data();
    if (z.avail_in == 0) {
      break;
    }
    do {
      z.avail_out = unsigned(outBuf.size());
      z.next_out = outBuf.data();
      rc = inflate(&z, Z_NO_FLUSH);
      if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR) {
        inflateEnd(&z);
        return total;
      }
      total += outBuf.size() - z.avail_out;
    } while (z.avail_out == 0 && rc != Z_STREAM_END);
  }
  complete = rc == Z_STREAM_END;
  inflateEnd(&z);
  return total;
}

// A data file named by `header` is a regular file (checked by type before it is opened).
void requireDataFile(const fs::path& header, const fs::path& data) {
  try {
    requireRegularFile(data, "image data");
  } catch (const InputError& e) {
    throw InputError(header.string(), "data file " + data.string() + ": " + e.problem());
  }
}

fs::path resolve(const fs::path& header, const std::string& name) {
  const fs::path p(name);
  return p.is_absolute() ? p : header.parent_path() / p;
}

bool isList(const std::string& spec) {
  std::istringstream is(spec);
  std::string first;
  is >> first;
  return lower(first) == "list";
}

// `pattern` with its one "%d" / "%0Nd" replaced by `index` ("%%" is a percent sign).
std::string formatIndex(const std::string& pattern, long long index, const std::string& where) {
  std::string out;
  int conversions = 0;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    const bool zero = j < pattern.size() && pattern[j] == '0';
    std::size_t width = 0;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j])) &&
           width < 100) {
      width = width * 10 + std::size_t(pattern[j++] - '0');
    }
    if (j >= pattern.size() || pattern[j] != 'd' || ++conversions > 1 || width > 32) {
      throw InputError(where, "data file pattern \"" + pattern + "\": expected one %d or %0Nd");
    }
    std::string digits = std::to_string(index);
    if (digits.size() < width) {
      digits.insert(0, width - digits.size(), zero ? '0' : ' ');
    }
    out += digits;
    i = j;
  }
  return out;
}

// The files an ElementDataFile / "data file" value names: one file, "LIST [subdim]" with the
// names on the remaining header lines, or "pattern%d min max step [subdim]".
std::vector<fs::path> dataFilesOf(const fs::path& header, const std::string& spec,
                                  std::istream& rest) {
  const std::string where = header.string();
  std::istringstream is(spec);
  std::string first;
  is >> first;
  std::vector<fs::path> files;
  if (isList(spec)) {
    std::string name;
    while (rest >> name) {
      if (files.size() >= kPolicy.maxDataFiles) {
        throw InputError(where, "LIST names more than " + std::to_string(kPolicy.maxDataFiles) +
                                    " data files");
      }
      files.push_back(resolve(header, name));
    }
    if (files.empty()) {
      throw InputError(where, "data file LIST names no files");
    }
    return files;
  }
  if (first.find('%') == std::string::npos) {
    return {resolve(header, trim(spec))};
  }
  long long lo = 0, hi = 0, step = 0;
  if (!(is >> lo >> hi >> step) || step == 0 || (hi - lo) / step < 0 ||
      std::size_t((hi - lo) / step) >= kPolicy.maxDataFiles) {
    throw InputError(where, "data file pattern \"" + spec +
                                "\": expected \"name%d min max step\" naming at most " +
                                std::to_string(kPolicy.maxDataFiles) + " files");
  }
  for (long long i = lo; step > 0 ? i <= hi : i >= hi; i += step) {
    files.push_back(resolve(header, formatIndex(first, i, where)));
  }
  return files;
}

// Bytes available in `files` (raw: sizes minus `skip` each; compressed: inflated, complete).
std::uint64_t dataBytes(const fs::path& header, const std::vector<fs::path>& files,
                        bool compressed, std::uint64_t offset, std::uint64_t skip) {
  std::uint64_t have = 0;
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    if (!in) {
      throw InputError(header.string(), "cannot open data file " + f.string());
    }
    in.seekg(std::streamoff(offset + skip));
    if (!compressed) {
      std::error_code ec;
      const std::uint64_t size = fs::file_size(f, ec);
      have += size > offset + skip ? size - offset - skip : 0;
      continue;
    }
    bool complete = false;
    have += inflatedSize(in, complete);
    if (!complete) {
      throw InputError(header.string(),
                       "cannot read: compressed data in " + f.string() +
                           " is corrupted or truncated");
    }
  }
  return have;
}

void requireBytes(const fs::path& header, std::uint64_t have, std::uint64_t need,
                  const std::vector<fs::path>& files, const char* format) {
  if (have < need) {
    throw InputError(header.string(),
                     std::string("cannot read ") + format + ": truncated, " +
                         std::to_string(have) + " bytes of " + std::to_string(need) +
                         " expected in " +
                         (files.size() == 1 ? files.front().string()
                                            : std::to_string(files.size()) + " data files"));
  }
}

}  // namespace

void requireFinite(const std::vector<double>& v, const std::string& where,
                   const std::string& field) {
  for (const double x : v) {
    if (!std::isfinite(x)) {
      throw InputError(where, field + ": expected finite numbers, got " + std::to_string(x));
    }
  }
}

namespace {
double det3(const std::array<double, 9>& m) {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
         m[2] * (m[3] * m[7] - m[4] * m[6]);
}

}  // namespace

// A 3x3 (row-major) matrix is invertible: |det| not tiny against the product of its row norms.
bool invertible3(const std::array<double, 9>& m) {
  double scale = 1.0;
  for (int r = 0; r < 3; ++r) {
    scale *= std::sqrt(m[r * 3] * m[r * 3] + m[r * 3 + 1] * m[r * 3 + 1] + m[r * 3 + 2] * m[r * 3 + 2]);
  }
  const double d = det3(m);
  return std::isfinite(d) && scale > 0.0 && std::abs(d) > 1e-6 * scale;
}

// ---- MetaImage ----------------------------------------------------------------------------

namespace {

struct MetaFields {
  int ndims = 0;
  std::string dataSpec;
  bool compressed = false;
  long long compressedSize = -1;
  long long headerSize = 0;
};

// One "Key = value" line of a MetaImage header, checked where it carries geometry or sizes.
void checkMetaField(const std::string& key, const std::string& value, MetaFields& m,
                    const std::string& where) {
  const std::string field = "header field " + key;
  if (key == "NDims") {
    char* end = nullptr;
    const long n = std::strtol(value.c_str(), &end, 10);
    if (end == value.c_str() || *end != '\0' || n < 2 || n > 3) {
      throw InputError(where, field + " = " + value + ": expected 2 or 3 (a 2-D or 3-D image)");
    }
    m.ndims = int(n);
    return;
  }
  const bool perAxis = key == "DimSize" || key == "ElementSpacing" || key == "ElementSize" ||
                       key == "Offset" || key == "Position" || key == "Origin";
  const bool matrix = key == "TransformMatrix" || key == "Rotation" || key == "Orientation";
  if (key == "CompressedData") {
    m.compressed = lower(value) == "true";
  } else if (key == "CompressedDataSize") {
    const auto v = numbersOf(value, where, field);
    if (v.size() != 1 || v[0] != std::floor(v[0]) || v[0] < 1.0 || v[0] > 0x1p62) {
      throw InputError(where, field + " = " + value + ": expected a byte count");
    }
    m.compressedSize = static_cast<long long>(v[0]);
  } else if (key == "HeaderSize") {
    const auto v = numbersOf(value, where, field);
    if (v.size() != 1 || v[0] != std::floor(v[0]) || v[0] < -1.0 || v[0] > 1e15) {
      throw InputError(where, field + " = " + value + ": expected -1 or a byte count");
    }
    m.headerSize = static_cast<long long>(v[0]);
  } else if (perAxis || matrix) {
    if (m.ndims == 0) {
      throw InputError(where, field + " comes before NDims");
    }
    const auto v = numbersOf(value, where, field);
    const std::size_t n = std::size_t(m.ndims);
    if (v.size() != (matrix ? n * n : n)) {
      throw InputError(where, field + ": expected " + std::to_string(matrix ? n * n : n) +
                                  " numbers, got " + std::to_string(v.size()));
    }
    requireFinite(v, where, field);
    for (const double x : v) {
      if (key == "DimSize" && (x < 1.0 || x != std::floor(x) || x > double(kPolicy.maxDimension))) {
        throw InputError(where, field + ": expected positive integers up to " +
                                    std::to_string(kPolicy.maxDimension));
      }
      if ((key == "ElementSpacing" || key == "ElementSize") && !(x > 0.0)) {
        throw InputError(where, field + ": expected spacings > 0");
      }
    }
    if (matrix) {
      std::array<double, 9> a{0, 0, 0, 0, 0, 0, 0, 0, 1};
      for (std::size_t r = 0; r < n; ++r) {
        for (std::size_t c = 0; c < n; ++c) {
          a[3 * r + c] = v[n * r + c];
        }
      }
      if (!invertible3(a)) {
        throw InputError(where, field + ": expected an invertible direction matrix");
      }
    }
  }
}

}  // namespace

MetaHeader checkMetaHeader(const fs::path& path) {
  const std::string where = path.string();
  requireRegularFile(path, "MetaImage header");
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    throw InputError(where, "cannot open");
  }
  MetaFields m;
  std::string line;
  std::size_t read = 0;
  bool dims = false;
  while (m.dataSpec.empty() && std::getline(f, line)) {
    read += line.size() + 1;
    if (read > kPolicy.maxHeaderBytes) {
      throw InputError(where, "no ElementDataFile within the first " +
                                  std::to_string(kPolicy.maxHeaderBytes) + " header bytes");
    }
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos) {
      continue;
    }
    const std::string key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
    if (key == "ElementDataFile") {
      m.dataSpec = value.empty() ? "?" : value;
    } else {
      checkMetaField(key, value, m, where);
      dims = dims || key == "DimSize";
    }
  }
  if (m.ndims == 0 || !dims || m.dataSpec.empty()) {
    throw InputError(where, "MetaImage header lacks NDims, DimSize or ElementDataFile");
  }
  if (m.compressed && m.compressedSize < 0 && m.dataSpec == "LOCAL") {
    throw InputError(where, "CompressedData = True without CompressedDataSize (MetaIO cannot "
                            "read it)");
  }
  MetaHeader h;
  h.compressed = m.compressed;
  h.headerSize = m.headerSize;
  if (m.dataSpec == "LOCAL") {
    h.local = true;
    h.localOffset = std::uint64_t(read);
    h.dataFiles = {path};
    return h;
  }
  h.dataFiles = dataFilesOf(path, m.dataSpec, f);
  for (const auto& d : h.dataFiles) {
    requireDataFile(path, d);
  }
  return h;
}

void checkMetaData(const fs::path& path, const MetaHeader& h, std::uint64_t needBytes) {
  const std::uint64_t skip = h.local || h.headerSize < 0 ? 0 : std::uint64_t(h.headerSize);
  const std::uint64_t have = dataBytes(path, h.dataFiles, h.compressed, h.localOffset, skip);
  requireBytes(path, have, needBytes, h.dataFiles, "MetaImage");
}

// ---- NRRD ---------------------------------------------------------------------------------

void checkNrrdData(const fs::path& path, std::uint64_t needBytes) {
  requireRegularFile(path, "NRRD image");
  std::ifstream f(path, std::ios::binary);
  std::string line, encoding = "raw", dataSpec;
  bool skips = false;
  std::size_t read = 0;
  while (!isList(dataSpec) && std::getline(f, line)) {
    read += line.size() + 1;
    if (read > kPolicy.maxHeaderBytes) {
      throw InputError(path.string(), "header longer than " +
                                          std::to_string(kPolicy.maxHeaderBytes) + " bytes");
    }
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
    }
    if (line.empty()) {
      break;  // the blank line ends the header
    }
    const std::size_t colon = line.find(':');
    if (line[0] == '#' || colon == std::string::npos || line.compare(colon, 2, ":=") == 0) {
      continue;
    }
    const std::string key = lower(line.substr(0, colon));
    const std::string value = trim(line.substr(colon + 1));
    if (key == "encoding") {
      encoding = lower(value);
    } else if (key == "data file" || key == "datafile") {
      dataSpec = value;
    } else if (key == "line skip" || key == "lineskip" || key == "byte skip" ||
               key == "byteskip") {
      skips = true;
    }
  }
  const std::vector<fs::path> files =
      dataSpec.empty() ? std::vector<fs::path>{path} : dataFilesOf(path, dataSpec, f);
  if (!dataSpec.empty()) {
    for (const auto& d : files) {
      requireDataFile(path, d);
    }
  }
  const bool gzip = encoding == "gzip" || encoding == "gz";
  if (needBytes == 0 || skips || (encoding != "raw" && !gzip)) {
    return;  // skips and text encodings: left to ITK, which reads them exactly
  }
  const std::uint64_t offset = dataSpec.empty() ? std::uint64_t(read) : 0;
  requireBytes(path, dataBytes(path, files, gzip, offset, 0), needBytes, files, "NRRD");
}

}  // namespace ablate::io::detail
