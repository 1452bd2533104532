#pragma once
// A fresh, empty folder per test process and name: <tmp>/<prefix>_<pid>/<name>.
#include <unistd.h>

#include <filesystem>
#include <string>

namespace ablate::testing {
inline std::filesystem::path freshTempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d = std::filesystem::temp_directory_path() /
                                  (prefix + "_" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}
}  // namespace ablate::testing
