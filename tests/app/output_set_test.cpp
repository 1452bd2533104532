// OutputSet: the output folder holds the earlier complete set or the new one, never a mix.
#include <sys/wait.h>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "ablate/error.hpp"
#include "output_set.hpp"

namespace ablate::app {
namespace {
namespace fs = std::filesystem;

std::map<std::string, std::string> readSet(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    std::ifstream in(e.path(), std::ios::binary);
    files[e.path().filename().string()] =
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return files;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

struct Folder {
  fs::path root = fs::temp_directory_path() / ("ablate_output_set_" + std::to_string(::getpid()));
  fs::path out = root / "out";
  Folder() {
    fs::remove_all(root);
    fs::create_directories(out);
    write(out / "report.json", "old report");
    write(out / "energy.nrrd", "old energy");
  }
  ~Folder() { fs::remove_all(root); }
  [[nodiscard]] std::size_t siblings() const {
    return std::size_t(std::distance(fs::directory_iterator(root), fs::directory_iterator()));
  }
};

TEST(OutputSet, CommitReplacesTheWholeSet) {
  const Folder f;
  {
    OutputSet set(f.out);
    write(set.path("report.json"), "new report");
    write(set.path("frame.png"), "new frame");
    EXPECT_EQ(readSet(f.out).at("report.json"), "old report");  // nothing visible before commit
    set.commit();
  }
  const auto files = readSet(f.out);
  EXPECT_EQ(files.size(), 2U);  // the old energy.nrrd is gone with the old set
  EXPECT_EQ(files.at("report.json"), "new report");
  EXPECT_EQ(files.at("frame.png"), "new frame");
  EXPECT_EQ(f.siblings(), 1U);  // no staging or old folder left
}

TEST(OutputSet, AFailedRunLeavesTheOldSetByteForByte) {
  const Folder f;
  const auto before = readSet(f.out);
  try {
    OutputSet set(f.out);
    write(set.path("report.json"), "half");
    throw InputError("scenario.json: beam.powerW", "fails mid-run");
  } catch (const InputError&) {
  }
  EXPECT_EQ(readSet(f.out), before);
  EXPECT_EQ(f.siblings(), 1U);
}

TEST(OutputSet, KilledRunsLeaveTheOldSetAndTheirStagingIsCleanedNextTime) {
  const Folder f;
  const auto before = readSet(f.out);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    OutputSet set(f.out);
    write(set.path("report.json"), "partial");
    ::_exit(0);  // as a kill would: no destructor, no commit
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_EQ(readSet(f.out), before);
  EXPECT_EQ(f.siblings(), 2U);  // the dead run's staging folder
  {
    OutputSet next(f.out);  // cleans it
    EXPECT_EQ(f.siblings(), 2U);  // out and this run's own staging folder
  }
  EXPECT_EQ(f.siblings(), 1U);
}

TEST(OutputSet, OutThatIsAFileOrADeviceIsRefusedByName) {
  const Folder f;
  write(f.root / "file", "x");
  for (const fs::path& p : {f.root / "file", fs::path("/dev/null")}) {
    try {
      OutputSet set(p);
      FAIL() << p;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--out"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  }
}

TEST(OutputSet, ANewFolderIsCreated) {
  const Folder f;
  const fs::path fresh = f.root / "a" / "b";
  {
    OutputSet set(fresh);
    write(set.path("report.json"), "r");
    set.commit();
  }
  EXPECT_EQ(readSet(fresh).at("report.json"), "r");
}

}  // namespace
}  // namespace ablate::app
