// InVesalius 3 project files (.inv3): a gzip-compressed tar holding main.plist (an XML
// property list describing the volume) and matrix.dat (raw little-endian int16, C order
// z, y, x). zlib inflates; the tar and plist structure are simple enough to walk here.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <zlib.h>

#include "ablate/error.hpp"
#include "io_detail.hpp"

namespace ablate::io::detail {
namespace {

struct GzCloser {
  void operator()(gzFile_s* f) const { gzclose(f); }
};

// Plist value: a scalar (string/integer/real), an array or a dict.
struct PNode {
  std::string tag;  // "string", "integer", "real", "array", "dict", "true", "false"
  std::string text;
  std::vector<PNode> items;
  std::vector<std::string> keys;  // dict: keys[i] names values[i] (no pair of an incomplete type)
  std::vector<PNode> values;
  [[nodiscard]] const PNode* get(const std::string& key) const {
    for (std::size_t i = 0; i < keys.size(); ++i) {
      if (keys[i] == key) {
        return &values[i];
      }
    }
    return nullptr;
  }
};

class PlistParser {
 public:
  PlistParser(const std::string& s, std::string where) : s_(s), where_(std::move(where)) {}
  PNode parseDocument() {
    skipTo("<plist");
    std::string tag = nextTag();  // the <plist ...> tag itself
    PNode root = parseValue(nextTag());
    return root;
  }

 private:
  const std::string& s_;
  std::string where_;
  std::size_t pos_ = 0;

  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(where_, "main.plist: " + what);
  }
  void skipTo(const char* token) {
    const std::size_t p = s_.find(token, pos_);
    if (p == std::string::npos) {
      fail(std::string("missing ") + token);
    }
    pos_ = p;
  }
  std::string nextTag() {
    const std::size_t a = s_.find('<', pos_);
    if (a == std::string::npos) {
      fail("unexpected end");
    }
    const std::size_t b = s_.find('>', a);
    if (b == std::string::npos) {
      fail("unterminated tag");
    }
    pos_ = b + 1;
    return s_.substr(a + 1, b - a - 1);
  }
  std::string textUntil(const std::string& close) {
    const std::size_t e = s_.find("</" + close + ">", pos_);
    if (e == std::string::npos) {
      fail("unterminated <" + close + ">");
    }
    std::string t = s_.substr(pos_, e - pos_);
    pos_ = e + close.size() + 3;
    return t;
  }
  PNode parseValue(const std::string& tag) {
    PNode n;
    if (!tag.empty() && tag.back() == '/') {  // <true/>, <false/>, <dict/>, <array/>
      n.tag = tag.substr(0, tag.size() - 1);
      return n;
    }
    n.tag = tag;
    if (tag == "dict") {
      for (;;) {
        const std::string t = nextTag();
        if (t == "/dict") {
          break;
        }
        if (t != "key") {
          fail("expected <key> in <dict>, got <" + t + ">");
        }
        std::string key = textUntil("key");
        n.keys.push_back(std::move(key));
        n.values.push_back(parseValue(nextTag()));
      }
    } else if (tag == "array") {
      for (;;) {
        const std::string t = nextTag();
        if (t == "/array") {
          break;
        }
        n.items.push_back(parseValue(t));
      }
    } else if (tag == "string" || tag == "integer" || tag == "real") {
      n.text = textUntil(tag);
    } else {
      fail("unexpected <" + tag + ">");
    }
    return n;
  }
};

std::uint64_t octal(const char* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n && p[i] != '\0' && p[i] != ' '; ++i) {
    if (p[i] < '0' || p[i] > '7') {
      return ~std::uint64_t{0};
    }
    v = v * 8 + std::uint64_t(p[i] - '0');
  }
  return v;
}

// Reads the tar members whose base names are wanted; others are skipped.
std::map<std::string, std::string> readTarMembers(const std::filesystem::path& path,
                                                  const std::vector<std::string>& wanted) {
  const std::string where = path.string();
  std::unique_ptr<gzFile_s, GzCloser> gz(gzopen(where.c_str(), "rb"));
  if (!gz) {
    throw InputError(where, "cannot open");
  }
  gzbuffer(gz.get(), 1U << 18);
  auto readExact = [&](char* dst, std::size_t n) {
    std::size_t done = 0;
    while (done < n) {
      const unsigned chunk = unsigned(std::min<std::size_t>(n - done, 1U << 30));
      const int got = gzread(gz.get(), dst + done, chunk);
      if (got <= 0) {
        int err = 0;
        const char* msg = gzerror(gz.get(), &err);
        throw InputError(where,
                         std::string("truncated or corrupted InVesalius file (gzip tar): ") +
                             (err != Z_OK && msg != nullptr ? msg : "unexpected end of data"));
      }
      done += std::size_t(got);
    }
  };
  std::map<std::string, std::string> out;
  std::array<char, 512> h{};
  std::string longName;
  for (;;) {
    readExact(h.data(), h.size());
    if (std::all_of(h.begin(), h.end(), [](char c) { return c == '\0'; })) {
      break;  // end marker
    }
    const std::uint64_t size = octal(h.data() + 124, 12);
    if (size > (std::uint64_t{1} << 34)) {  // also catches the non-octal marker ~0
      throw InputError(where, "corrupted tar header in InVesalius file");
    }
    std::string name = longName.empty() ? std::string(h.data(), strnlen(h.data(), 100)) : longName;
    longName.clear();
    const char type = h[156];
    const std::size_t padded = std::size_t((size + 511) / 512 * 512);
    std::string data(padded, '\0');
    const std::string base =
        name.substr(name.find_last_of('/') == std::string::npos ? 0 : name.find_last_of('/') + 1);
    const bool want = std::find(wanted.begin(), wanted.end(), base) != wanted.end();
    readExact(data.data(), padded);
    if (type == 'L') {  // GNU long name for the next member
      longName.assign(data.data(), strnlen(data.data(), std::size_t(size)));
      continue;
    }
    if (want && (type == '0' || type == '\0')) {
      data.resize(std::size_t(size));
      out[base] = std::move(data);
      if (out.size() == wanted.size()) {
        break;
      }
    }
  }
  return out;
}

double number(const PNode* n, const std::string& where, const std::string& field) {
  if (n == nullptr || (n->tag != "integer" && n->tag != "real")) {
    throw InputError(where, "main.plist: " + field + ": expected a number");
  }
  try {
    return std::stod(n->text);
  } catch (const std::exception&) {
    throw InputError(where,
                     "main.plist: " + field + ": expected a number, got \"" + n->text + "\"");
  }
}

}  // namespace

HuVolume readInv3(const std::filesystem::path& path) {
  const std::string where = path.string();
  auto members = readTarMembers(path, {"main.plist", "matrix.dat"});
  if (members.count("main.plist") == 0) {
    throw InputError(where, "InVesalius file without main.plist");
  }
  const PNode root = PlistParser(members["main.plist"], where).parseDocument();
  if (root.tag != "dict") {
    throw InputError(where, "main.plist: expected a dict at the top");
  }
  if (const PNode* mod = root.get("modality"); mod != nullptr && mod->text != "CT") {
    throw InputError(where, "main.plist: modality is \"" + mod->text + "\"; expected CT");
  }
  const PNode* matrix = root.get("matrix");
  if (matrix == nullptr || matrix->tag != "dict") {
    throw InputError(where, "main.plist: missing matrix");
  }
  const PNode* dtype = matrix->get("dtype");
  if (dtype == nullptr || dtype->text != "int16") {
    throw InputError(where, "main.plist: matrix.dtype: expected int16");
  }
  const PNode* file = matrix->get("filename");
  if (file == nullptr || file->text != "matrix.dat") {
    throw InputError(where, "main.plist: matrix.filename: expected matrix.dat");
  }
  const PNode* shape = matrix->get("shape");
  const PNode* spacing = root.get("spacing");
  if (shape == nullptr || shape->items.size() != 3) {
    throw InputError(where, "main.plist: matrix.shape: expected 3 numbers");
  }
  if (spacing == nullptr || spacing->items.size() != 3) {
    throw InputError(where, "main.plist: spacing: expected 3 numbers");
  }

  Grid g;
  // shape is (z, y, x); spacing is (x, y, z). InVesalius keeps no origin or direction:
  // the volume is placed axis-aligned at the origin.
  for (int a = 0; a < 3; ++a) {
    const double n = number(&shape->items[std::size_t(2 - a)], where, "matrix.shape");
    if (n < 1 || n > 65535 || n != std::floor(n)) {
      throw InputError(where, "main.plist: matrix.shape: bad size");
    }
    g.size[a] = int(n);
    g.spacingMm[a] = number(&spacing->items[std::size_t(a)], where, "spacing");
  }
  g.validate(where.c_str());
  if (members.count("matrix.dat") == 0) {
    throw InputError(where, "InVesalius file without matrix.dat");
  }
  const std::string& raw = members["matrix.dat"];
  if (raw.size() != g.voxelCount() * 2) {
    throw InputError(where, "matrix.dat holds " + std::to_string(raw.size()) + " bytes; expected " +
                                std::to_string(g.voxelCount() * 2) + " for the plist's shape");
  }
  std::vector<std::int16_t> hu(g.voxelCount());
  for (std::size_t i = 0; i < hu.size(); ++i) {  // little-endian regardless of the host
    const auto lo = std::uint16_t(std::uint8_t(raw[2 * i]));
    const auto hi = std::uint16_t(std::uint8_t(raw[2 * i + 1]));
    hu[i] = std::int16_t(std::uint16_t(lo | std::uint16_t(hi << 8)));
  }
  return {g, std::move(hu)};
}

}  // namespace ablate::io::detail
