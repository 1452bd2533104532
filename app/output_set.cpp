// An output folder replaced atomically as one set (see output_set.hpp).
#include "output_set.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <system_error>

#include "ablate/error.hpp"

namespace ablate::app {
namespace fs = std::filesystem;
namespace {

// Names of the hidden siblings: ".<name>.staging-<pid>" and ".<name>.old-<pid>".
std::string sibling(const fs::path& out, const char* kind, long pid) {
  return "." + out.filename().string() + "." + kind + "-" + std::to_string(pid);
}

bool processAlive(long pid) { return pid > 0 && (::kill(pid_t(pid), 0) == 0 || errno == EPERM); }

void syncFolder(const fs::path& dir) {
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const int fd = ::open(e.path().c_str(), O_RDONLY | O_CLOEXEC);
    if (fd >= 0) {
      (void)::fsync(fd);
      ::close(fd);
    }
  }
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    (void)::fsync(fd);
    ::close(fd);
  }
}

// Removes the siblings ".<name>.<kind>-<pid>" of `target` whose process is gone.
void removeDeadSiblings(const fs::path& parent, const fs::path& target, const char* kind) {
  const std::string full = sibling(target, kind, 0);
  const std::string prefix = full.substr(0, full.size() - 1);
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(parent, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) {
      continue;
    }
    char* end = nullptr;
    const long pid = std::strtol(name.c_str() + prefix.size(), &end, 10);
    if (end != nullptr && *end == '\0' && !processAlive(pid)) {
      fs::remove_all(e.path(), ec);
    }
  }
}

fs::path parentOf(const fs::path& p) { return p.parent_path().empty() ? fs::path(".") : p.parent_path(); }

void syncFile(const fs::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd >= 0) {
    (void)::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

void removeStaleOutputSets(const fs::path& outDir) {
  const fs::path parent = parentOf(outDir);
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    return;
  }
  // A run killed between the two renames of the fallback swap: the earlier set is the old one.
  if (!fs::exists(fs::symlink_status(outDir, ec))) {
    const std::string oldPrefix = "." + outDir.filename().string() + ".old-";
    for (const fs::directory_entry& e : fs::directory_iterator(parent, ec)) {
      if (e.path().filename().string().rfind(oldPrefix, 0) == 0) {
        fs::rename(e.path(), outDir, ec);
        break;
      }
    }
  }
  for (const char* kind : {"staging", "old"}) {
    removeDeadSiblings(parent, outDir, kind);
  }
}

OutputSet::OutputSet(fs::path outDir, const std::string& option)
    : out_(std::move(outDir)), option_(option) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(out_, ec);
  if (fs::exists(st) && !fs::is_directory(st)) {
    throw InputError(option_ + " " + out_.string(),
                     "is not a folder (a file, a device or a link); expected a folder to write "
                     "the run's outputs into, or a path that does not exist yet");
  }
  const fs::path parent = parentOf(out_);
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent)) {
    throw InputError(option_ + " " + out_.string(),
                     "cannot create its parent folder: " + ec.message());
  }
  removeStaleOutputSets(out_);
  staging_ = parent / sibling(out_, "staging", long(::getpid()));
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec) || ec) {
    throw InputError(option_ + " " + out_.string(),
                     "cannot create a folder beside it to stage the outputs: " +
                         (ec ? ec.message() : std::string("already exists")));
  }
}

OutputSet::~OutputSet() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void OutputSet::commit() {
  syncFolder(staging_);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(out_, ec))) {
    fs::rename(staging_, out_);  // nothing to replace: one rename
  } else if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, out_.c_str(), RENAME_EXCHANGE) !=
             0) {
    const int err = errno;
    if (err != EINVAL && err != ENOSYS) {
      throw InputError(option_ + " " + out_.string(),
                       std::string("cannot swap the new outputs in: ") + std::strerror(err) +
                           "; the earlier outputs are unchanged");
    }
    // A file system without the exchange: two renames. A kill between them leaves the earlier
    // set under the old name, which the next OutputSet for this folder puts back.
    const fs::path old = staging_.parent_path() / sibling(out_, "old", long(::getpid()));
    fs::rename(out_, old);
    fs::rename(staging_, out_);
    fs::rename(old, staging_);
  }
  committed_ = true;
  // The staging name now holds the earlier set: rename it out of the way, then remove it.
  const fs::path old = staging_.parent_path() / sibling(out_, "old", long(::getpid()));
  fs::rename(staging_, old, ec);
  fs::remove_all(ec ? staging_ : old, ec);
  const int fd = ::open(staging_.parent_path().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    (void)::fsync(fd);
    ::close(fd);
  }
}

RecordingFile::RecordingFile(fs::path target, const std::string& option)
    : target_(std::move(target)), option_(option) {
  std::error_code ec;
  const fs::file_status st = fs::status(target_, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    throw InputError(option_ + " " + target_.string(),
                     "is not a regular file (a folder or a device); expected a recording file "
                     "(JSON Lines) to write, or a path that does not exist yet");
  }
  const fs::path parent = parentOf(target_);
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent)) {
    throw InputError(option_ + " " + target_.string(),
                     "cannot create its folder: " + ec.message());
  }
  removeDeadSiblings(parent, target_, "part");
  temp_ = parent / sibling(target_, "part", long(::getpid()));
}

RecordingFile::~RecordingFile() {
  if (!committed_ && !keptPrefix()) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

bool RecordingFile::keptPrefix() const {
  std::FILE* f = std::fopen(temp_.c_str(), "rb");
  if (f == nullptr) {
    return false;
  }
  int lines = 0;
  for (int ch = std::fgetc(f); ch != EOF && lines < 2; ch = std::fgetc(f)) {
    lines += ch == '\n' ? 1 : 0;
  }
  std::fclose(f);
  return lines >= 2;
}

void RecordingFile::commit() {
  syncFile(temp_);
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) {
    throw InputError(option_ + " " + target_.string(),
                     "cannot rename the finished recording onto it: " + ec.message() +
                         "; the recording is in " + temp_.string());
  }
  committed_ = true;
  syncFile(parentOf(target_));
}

}  // namespace ablate::app
