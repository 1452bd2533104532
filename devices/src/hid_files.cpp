#include "ablate/devices/hid_files.hpp"

#include <cctype>
#include <fstream>
#include <iterator>
#include <sstream>

#include "ablate/error.hpp"
#include "ablate/regular_file.hpp"

namespace ablate::devices {
namespace {

std::string slurp(const std::filesystem::path& file, const std::string& what) {
  requireRegularFile(file, what);
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(file.string(), "cannot open file");
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int hexDigit(char c) {
  if (c >= '0' && c <= '9') {
    return c - '0';
  }
  if (c >= 'a' && c <= 'f') {
    return c - 'a' + 10;
  }
  if (c >= 'A' && c <= 'F') {
    return c - 'A' + 10;
  }
  return -1;
}

std::uint8_t parseHexByte(const std::string& tok, const std::string& where) {
  if (tok.size() > 2 && tok[0] == '0' && (tok[1] == 'x' || tok[1] == 'X')) {
    return parseHexByte(tok.substr(2), where);
  }
  if (tok.empty() || tok.size() > 2 || hexDigit(tok[0]) < 0 ||
      (tok.size() == 2 && hexDigit(tok[1]) < 0)) {
    throw InputError(where, "\"" + tok + "\" is not a hex byte");
  }
  int v = hexDigit(tok[0]);
  if (tok.size() == 2) {
    v = v * 16 + hexDigit(tok[1]);
  }
  return static_cast<std::uint8_t>(v);
}

}  // namespace

std::vector<std::uint8_t> parseHexBytes(const std::string& text, const std::string& where) {
  std::istringstream in(text);
  std::vector<std::uint8_t> out;
  std::string tok;
  while (in >> tok) {
    out.push_back(parseHexByte(tok, where));
  }
  return out;
}

std::vector<std::uint8_t> readDescriptorFile(const std::filesystem::path& file) {
  const std::string data = slurp(file, "HID report descriptor");
  bool text = !data.empty();
  for (const char c : data) {
    if (!(std::isxdigit(static_cast<unsigned char>(c)) || std::isspace(static_cast<unsigned char>(c)) ||
          c == 'R' || c == ':' || c == 'x')) {
      text = false;
      break;
    }
  }
  if (!text) {
    return {data.begin(), data.end()};
  }
  const std::string& body = data;
  if (body.rfind("R:", 0) == 0) {  // hid-recorder line: "R: <length> <bytes...>"
    std::istringstream in(body.substr(2));
    std::size_t len = 0;
    in >> len;
    std::string rest((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto bytes = parseHexBytes(rest, file.string());
    if (bytes.size() != len) {
      throw InputError(file.string(), "R: line declares " + std::to_string(len) + " bytes, has " +
                                          std::to_string(bytes.size()));
    }
    return bytes;
  }
  auto bytes = parseHexBytes(body, file.string());
  if (bytes.empty()) {
    throw InputError(file.string(), "no descriptor bytes");
  }
  return bytes;
}

HidRecording parseHidRecorder(const std::string& text, const std::string& where) {
  HidRecording rec;
  std::istringstream in(text);
  std::string line;
  int lineNo = 0;
  std::string name;
  while (std::getline(in, line)) {
    ++lineNo;
    const std::string here = where + ":" + std::to_string(lineNo);
    if (line.size() < 2 || line[1] != ':') {
      continue;  // comments, blank lines
    }
    std::istringstream ls(line.substr(2));
    switch (line[0]) {
      case 'R': {
        std::size_t len = 0;
        if (!(ls >> len)) {
          throw InputError(here, "R: line without a length");
        }
        std::string rest((std::istreambuf_iterator<char>(ls)), std::istreambuf_iterator<char>());
        rec.descriptor = parseHexBytes(rest, here);
        if (rec.descriptor.size() != len) {
          throw InputError(here, "R: line declares " + std::to_string(len) + " bytes, has " +
                                     std::to_string(rec.descriptor.size()));
        }
        break;
      }
      case 'N': {
        std::getline(ls >> std::ws, name);
        if (rec.identity) {
          rec.identity->product = name;
        }
        break;
      }
      case 'I': {
        std::string bus, vid, pid;
        if (!(ls >> bus >> vid >> pid)) {
          throw InputError(here, "I: line needs \"bus vid pid\"");
        }
        DeviceIdentity id;
        try {
          id.vendorId = static_cast<std::uint16_t>(std::stoul(vid, nullptr, 16));
          id.productId = static_cast<std::uint16_t>(std::stoul(pid, nullptr, 16));
        } catch (const std::exception&) {
          throw InputError(here, "I: line needs hex vid and pid");
        }
        id.product = name;
        rec.identity = id;
        break;
      }
      case 'E': {
        std::string t;
        std::size_t len = 0;
        if (!(ls >> t >> len)) {
          throw InputError(here, "E: line needs \"<seconds> <length> <bytes...>\"");
        }
        RawReport r;
        try {
          std::size_t used = 0;
          r.timeS = std::stod(t, &used);
          if (used != t.size()) {
            throw std::invalid_argument(t);
          }
        } catch (const std::exception&) {
          throw InputError(here, "\"" + t + "\" is not a time in seconds");
        }
        std::string rest((std::istreambuf_iterator<char>(ls)), std::istreambuf_iterator<char>());
        r.bytes = parseHexBytes(rest, here);
        if (r.bytes.size() != len) {
          throw InputError(here, "E: line declares " + std::to_string(len) + " bytes, has " +
                                     std::to_string(r.bytes.size()));
        }
        rec.reports.push_back(std::move(r));
        break;
      }
      default: break;  // other hid-recorder lines (P: phys, D: device index)
    }
  }
  return rec;
}

HidRecording readHidRecorder(const std::filesystem::path& file) {
  return parseHidRecorder(slurp(file, "hid-recorder reports"), file.string());
}

}  // namespace ablate::devices
