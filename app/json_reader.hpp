#pragma once
// Reading JSON input with errors that name the file and the JSON path
// ("scenarios/liver.json: beam.profile: unknown value \"gausian\" (expected ...)"), and with
// every key that nobody read reported as an error, so a typo never silently becomes a default.
#include <array>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "ablate/error.hpp"

namespace ablate::app {

class JsonObject {
 public:
  // `json` must be an object; otherwise InputError at `path`.
  JsonObject(const nlohmann::json& json, std::string file, std::string path);

  [[nodiscard]] bool has(const std::string& key) const { return json_.contains(key); }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] std::string at(const std::string& key) const;  // path of a member
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const;

  // The raw member (marked as read); InputError when absent.
  const nlohmann::json& raw(const std::string& key);
  [[nodiscard]] JsonObject object(const std::string& key);

  double number(const std::string& key);
  double number(const std::string& key, double fallback);
  // Finite number with lo <= x (or lo < x when strictLo) and x <= hi.
  double number(const std::string& key, std::optional<double> fallback, double lo, double hi,
                bool strictLo = false);
  int integer(const std::string& key, std::optional<int> fallback, int lo, int hi);
  bool boolean(const std::string& key, std::optional<bool> fallback);
  std::string string(const std::string& key, std::optional<std::string> fallback = std::nullopt);
  // One of `choices`; the message lists them.
  std::string choice(const std::string& key, const std::vector<std::string>& choices,
                     std::optional<std::string> fallback = std::nullopt);
  // A closed set named in the file, parsed once into its enum: `names` pairs each spelling
  // with its value, and the message for any other spelling lists them.
  template <class E>
  E choice(const std::string& key, const std::vector<std::pair<std::string, E>>& names,
           std::optional<E> fallback = std::nullopt);
  // A key that left the format: InputError at `key` saying so and what to use instead.
  void removed(const std::string& key, const std::string& instead) const;
  std::array<double, 3> vec3(const std::string& key,
                             std::optional<std::array<double, 3>> fallback = std::nullopt);
  std::vector<double> numbers(const std::string& key, std::size_t minCount = 0);

  // InputError naming the first key that was never read.
  void finish() const;

 private:
  const nlohmann::json& json_;
  std::string file_;
  std::string path_;
  std::set<std::string> used_;
};

template <class E>
E JsonObject::choice(const std::string& key, const std::vector<std::pair<std::string, E>>& names,
                     std::optional<E> fallback) {
  std::vector<std::string> spellings;
  std::optional<std::string> fallbackName;
  for (const auto& [name, value] : names) {
    spellings.push_back(name);
    if (fallback && value == *fallback) {
      fallbackName = name;
    }
  }
  const std::string v = choice(key, spellings, fallbackName);
  for (const auto& [name, value] : names) {
    if (name == v) {
      return value;
    }
  }
  fail(key, "unknown value \"" + v + "\"");  // unreachable: choice() checked it
}

// "a.b" + "c" -> "a.b.c"; "" + "c" -> "c"; index -> "a.b[3]".
std::string joinPath(const std::string& base, const std::string& key);
std::string indexPath(const std::string& base, std::size_t index);
// Parses a JSON file; InputError naming the file (and line/column) when it cannot.
nlohmann::json readJsonFile(const std::string& file);

}  // namespace ablate::app
