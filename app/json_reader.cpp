#include "json_reader.hpp"

#include "ablate/regular_file.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace ablate::app {

std::string joinPath(const std::string& base, const std::string& key) {
  return base.empty() ? key : base + "." + key;
}
std::string indexPath(const std::string& base, std::size_t index) {
  return base + "[" + std::to_string(index) + "]";
}

namespace {
std::string where(const std::string& file, const std::string& path) {
  if (file.empty()) {
    return path;
  }
  return path.empty() ? file : file + ": " + path;
}
const char* typeName(const nlohmann::json& j) {
  return j.type_name();
}
}  // namespace

JsonObject::JsonObject(const nlohmann::json& json, std::string file, std::string path)
    : json_(json), file_(std::move(file)), path_(std::move(path)) {
  if (!json_.is_object()) {
    throw InputError(where(file_, path_),
                     std::string("expected an object, got ") + typeName(json_));
  }
}

std::string JsonObject::at(const std::string& key) const {
  return joinPath(path_, key);
}

void JsonObject::fail(const std::string& key, const std::string& problem) const {
  throw InputError(where(file_, key.empty() ? path_ : at(key)), problem);
}

const nlohmann::json& JsonObject::raw(const std::string& key) {
  if (!json_.contains(key)) {
    fail(key, "is required");
  }
  used_.insert(key);
  return json_.at(key);
}

JsonObject JsonObject::object(const std::string& key) {
  return JsonObject(raw(key), file_, at(key));
}

double JsonObject::number(const std::string& key) {
  const auto& j = raw(key);
  if (!j.is_number()) {
    fail(key, std::string("expected a number, got ") + typeName(j));
  }
  const double v = j.get<double>();
  if (!std::isfinite(v)) {
    fail(key, "must be finite");
  }
  return v;
}
double JsonObject::number(const std::string& key, double fallback) {
  return has(key) ? number(key) : fallback;
}
double JsonObject::number(const std::string& key, std::optional<double> fallback, double lo,
                          double hi, bool strictLo) {
  if (!has(key)) {
    if (!fallback) {
      fail(key, "is required");
    }
    return *fallback;
  }
  const double v = number(key);
  const bool okLo = strictLo ? v > lo : v >= lo;
  if (!okLo || v > hi) {
    std::ostringstream os;
    os << "must lie in " << (strictLo ? "(" : "[") << lo << ", " << hi << "], got " << v;
    fail(key, os.str());
  }
  return v;
}
int JsonObject::integer(const std::string& key, std::optional<int> fallback, int lo, int hi) {
  if (!has(key)) {
    if (!fallback) {
      fail(key, "is required");
    }
    return *fallback;
  }
  const auto& j = raw(key);
  if (!j.is_number_integer()) {
    fail(key,
         std::string("expected an integer, got ") + (j.is_number() ? "a fraction" : typeName(j)));
  }
  const auto v = j.get<long long>();
  if (v < lo || v > hi) {
    fail(key, "must lie in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                  std::to_string(v));
  }
  return int(v);
}
bool JsonObject::boolean(const std::string& key, std::optional<bool> fallback) {
  if (!has(key)) {
    if (!fallback) {
      fail(key, "is required");
    }
    return *fallback;
  }
  const auto& j = raw(key);
  if (!j.is_boolean()) {
    fail(key, std::string("expected true or false, got ") + typeName(j));
  }
  return j.get<bool>();
}
std::string JsonObject::string(const std::string& key, std::optional<std::string> fallback) {
  if (!has(key)) {
    if (!fallback) {
      fail(key, "is required");
    }
    return *fallback;
  }
  const auto& j = raw(key);
  if (!j.is_string()) {
    fail(key, std::string("expected a string, got ") + typeName(j));
  }
  return j.get<std::string>();
}
std::string JsonObject::choice(const std::string& key, const std::vector<std::string>& choices,
                               std::optional<std::string> fallback) {
  std::string v = string(key, std::move(fallback));
  for (const auto& c : choices) {
    if (c == v) {
      return v;
    }
  }
  std::string list;
  for (const auto& c : choices) {
    list += (list.empty() ? "\"" : ", \"") + c + "\"";
  }
  fail(key, "unknown value \"" + v + "\" (expected one of " + list + ")");
}
void JsonObject::removed(const std::string& key, const std::string& instead) const {
  if (has(key)) {
    fail(key, "was removed from the format (nothing read it); " + instead);
  }
}
std::array<double, 3> JsonObject::vec3(const std::string& key,
                                       std::optional<std::array<double, 3>> fallback) {
  if (!has(key)) {
    if (!fallback) {
      fail(key, "is required");
    }
    return *fallback;
  }
  const auto v = numbers(key, 3);
  if (v.size() != 3) {
    fail(key, "expected 3 numbers [x, y, z], got " + std::to_string(v.size()));
  }
  return {v[0], v[1], v[2]};
}
std::vector<double> JsonObject::numbers(const std::string& key, std::size_t minCount) {
  const auto& j = raw(key);
  if (!j.is_array()) {
    fail(key, std::string("expected an array of numbers, got ") + typeName(j));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>())) {
      throw InputError(where(file_, indexPath(at(key), i)), "expected a finite number");
    }
    out.push_back(j[i].get<double>());
  }
  if (out.size() < minCount) {
    fail(key, "expected at least " + std::to_string(minCount) + " numbers, got " +
                  std::to_string(out.size()));
  }
  return out;
}

void JsonObject::finish() const {
  for (const auto& [k, v] : json_.items()) {
    if (!used_.count(k)) {
      fail(k, "unknown key");
    }
  }
}

namespace {

// Builds the document like nlohmann's own DOM parser, and in addition refuses duplicate keys,
// numbers beyond double and nesting deeper than the cap, each naming the file and JSON path.
class StrictSax {
 public:
  using json = nlohmann::json;
  explicit StrictSax(std::string file) : file_(std::move(file)) {}

  bool null() { return put(nullptr); }
  bool boolean(bool v) { return put(v); }
  bool number_integer(json::number_integer_t v) { return put(v); }
  bool number_unsigned(json::number_unsigned_t v) { return put(v); }
  bool number_float(json::number_float_t v, const json::string_t& text) {
    if (!std::isfinite(v)) {
      overflow(text);
    }
    return put(v);
  }
  bool string(json::string_t& v) { return put(std::move(v)); }
  bool binary(json::binary_t& v) { return put(std::move(v)); }
  bool start_object(std::size_t /*size*/) { return open(json::object()); }
  bool start_array(std::size_t /*size*/) { return open(json::array()); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool key(json::string_t& k) {
    Frame& f = stack_.back();
    if (f.node->contains(k)) {
      throw InputError(where(file_, joinPath(pathTo(stack_.size() - 1, false), k)),
                       "duplicate key (each key may appear once in an object)");
    }
    f.key = k;
    return true;
  }
  template <class Exception>
  bool parse_error(std::size_t /*position*/, const std::string& token, const Exception& e) {
    if (e.id == 406) {  // out_of_range: a number that does not fit a double
      overflow(token);
    }
    std::string msg = e.what();
    if (const auto p = msg.find("parse error"); p != std::string::npos) {
      msg = msg.substr(p);
    }
    throw InputError(file_, "not valid JSON: " + msg);
  }

  json result() { return std::move(root_); }

 private:
  struct Frame {
    json* node;
    std::string key;  // objects: the member being read
  };

  [[noreturn]] void overflow(const std::string& text) const {
    const std::string shown = text.size() > 40 ? text.substr(0, 37) + "..." : text;
    throw InputError(where(file_, pathTo(stack_.size(), true)),
                     "number " + shown + " is beyond the range of a double");
  }
  // JSON path of the value being read in frame `depth` - 1 ("" at the top).
  [[nodiscard]] std::string pathTo(std::size_t depth, bool pending) const {
    std::string p;
    for (std::size_t i = 0; i < depth; ++i) {
      const Frame& f = stack_[i];
      if (f.node->is_object()) {
        p = joinPath(p, f.key);
      } else {
        const bool innermost = i + 1 == depth;
        const std::size_t n = f.node->size();
        p = indexPath(p, innermost && pending ? n : n - 1);
      }
    }
    return p;
  }
  template <class V>
  json* insert(V&& v) {
    if (stack_.empty()) {
      root_ = json(std::forward<V>(v));
      return &root_;
    }
    json& parent = *stack_.back().node;
    if (parent.is_object()) {
      return &(parent[stack_.back().key] = json(std::forward<V>(v)));
    }
    parent.push_back(json(std::forward<V>(v)));
    return &parent.back();
  }
  template <class V>
  bool put(V&& v) {
    insert(std::forward<V>(v));
    return true;
  }
  bool open(json container) {
    if (stack_.size() >= kJsonLimits.maxDepth) {
      throw InputError(where(file_, pathTo(stack_.size(), true)),
                       "nested deeper than " + std::to_string(kJsonLimits.maxDepth) +
                           " objects/arrays (the cap)");
    }
    stack_.push_back({insert(std::move(container)), {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }

  std::string file_;
  json root_;
  std::vector<Frame> stack_;
};

}  // namespace

nlohmann::json parseJsonText(const std::string& text, const std::string& file) {
  if (text.size() > kJsonLimits.maxBytes) {
    throw InputError(file, "JSON text of " + std::to_string(text.size()) +
                               " bytes is over the cap of " + std::to_string(kJsonLimits.maxBytes));
  }
  StrictSax sax(file);
  nlohmann::json::sax_parse(text, &sax, nlohmann::json::input_format_t::json, true,
                            /*ignore_comments=*/false);
  return sax.result();
}

nlohmann::json readJsonFile(const std::string& file) {
  std::error_code missing;
  if (!std::filesystem::exists(file, missing)) {
    throw InputError(file, "cannot open the file: not found");
  }
  requireRegularFile(file, "JSON");
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (!ec && size > kJsonLimits.maxBytes) {
    throw InputError(file, "file of " + std::to_string(size) + " bytes is over the cap of " +
                               std::to_string(kJsonLimits.maxBytes) + " bytes for JSON input");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(file, "cannot open the file");
  }
  std::string text;
  text.resize(std::size_t(ec ? 0 : size));
  in.read(text.data(), std::streamsize(text.size()));
  text.resize(std::size_t(in.gcount()));
  return parseJsonText(text, file);
}

}  // namespace ablate::app
