#include "json_reader.hpp"

#include <cmath>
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

nlohmann::json readJsonFile(const std::string& file) {
  std::ifstream in(file);
  if (!in) {
    throw InputError(file, "cannot open the file");
  }
  try {
    return nlohmann::json::parse(in, nullptr, true, /*ignore_comments=*/false);
  } catch (const nlohmann::json::parse_error& e) {
    std::string msg = e.what();
    if (const auto p = msg.find("parse error"); p != std::string::npos) {
      msg = msg.substr(p);
    }
    throw InputError(file, "not valid JSON: " + msg);
  }
}

}  // namespace ablate::app
