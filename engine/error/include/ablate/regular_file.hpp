#pragma once
// Refuses, by type and before anything opens it, an input that is not a regular file: a FIFO
// or a device would block or never end (/dev/zero), a folder cannot be read as a file.
#include <filesystem>
#include <string>

#include "ablate/error.hpp"

namespace ablate {

// InputError(path, "...; expected a regular file") unless `path` names a regular file
// (symbolic links are followed). `what` says what the file was meant to be ("volume").
inline void requireRegularFile(const std::filesystem::path& path, const std::string& what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  const std::string expected = "; expected a regular file (" + what + ")";
  switch (st.type()) {
    case fs::file_type::regular:
      return;
    case fs::file_type::not_found:
      throw InputError(path.string(), "file not found" + expected);
    case fs::file_type::directory:
      throw InputError(path.string(), "is a folder" + expected);
    case fs::file_type::fifo:
      throw InputError(path.string(), "is a FIFO (named pipe)" + expected);
    case fs::file_type::character:
    case fs::file_type::block:
      throw InputError(path.string(), "is a device" + expected);
    case fs::file_type::socket:
      throw InputError(path.string(), "is a socket" + expected);
    default:
      throw InputError(path.string(),
                       (ec ? "cannot be inspected (" + ec.message() + ")" : "is not a file") +
                           expected);
  }
}

}  // namespace ablate
