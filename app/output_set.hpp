#pragma once
// A run's outputs replaced as one set. Files are written into a staging folder beside the
// output folder; commit() swaps the staging folder and the output folder in one atomic
// rename (Linux renameat2 RENAME_EXCHANGE), then removes the old set. So after a failure, a
// full disk or a kill at any point, the output folder holds exactly the earlier complete set
// or exactly the new one. Staging and old folders a killed run left behind are removed when
// the next OutputSet for the same folder is made.
#include <filesystem>
#include <string>

namespace ablate::app {

class OutputSet {
 public:
  // Checks that `outDir` is a folder or does not exist yet (its parent is created), and
  // creates a fresh staging folder. Throws InputError naming `option` (e.g. "--out") when
  // `outDir` is a file, a device or not writable.
  explicit OutputSet(std::filesystem::path outDir, const std::string& option = "--out");
  // Removes the staging folder unless commit() ran.
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // Where to write the file `name` of the set now.
  [[nodiscard]] std::filesystem::path path(const std::string& name) const { return staging_ / name; }
  [[nodiscard]] const std::filesystem::path& stagingDir() const { return staging_; }
  [[nodiscard]] const std::filesystem::path& outDir() const { return out_; }
  // Swaps the staged set in as the output folder (syncing it first) and removes the old one.
  void commit();

 private:
  std::filesystem::path out_;
  std::filesystem::path staging_;
  std::string option_;
  bool committed_ = false;
};

// Removes the staging and old folders that earlier, killed runs left beside `outDir`.
void removeStaleOutputSets(const std::filesystem::path& outDir);

// A recording (JSON Lines) written under a temporary name beside its target,
// ".<name>.part-<pid>", and renamed onto the target by commit(). The recorder flushes every
// line, so a kill leaves a valid prefix under the temporary name (replayable as it is), and the
// target keeps the earlier recording byte for byte until commit(). The next RecordingFile for
// the same target removes temporary files whose process is gone.
class RecordingFile {
 public:
  // Throws InputError naming `option` when `target` is a folder or a device, or its folder
  // cannot be created. Creates nothing but that folder.
  explicit RecordingFile(std::filesystem::path target, const std::string& option);
  // Without commit(): removes the temporary file if it holds no sample (header only),
  // otherwise leaves it (the valid prefix; see keptPrefix()).
  ~RecordingFile();
  RecordingFile(const RecordingFile&) = delete;
  RecordingFile& operator=(const RecordingFile&) = delete;

  [[nodiscard]] const std::filesystem::path& tempPath() const { return temp_; }
  [[nodiscard]] const std::filesystem::path& target() const { return target_; }
  // True when the temporary file holds more than its header line.
  [[nodiscard]] bool keptPrefix() const;
  // Syncs the temporary file and renames it onto the target.
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  std::string option_;
  bool committed_ = false;
};

}  // namespace ablate::app
