// The `ablate phantom`, `plant` and `convert` commands as a user runs them.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "ablate/io.hpp"
#include "ablate/phantoms.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace {
fs::path dir() {
  static const fs::path d = [] {
    const fs::path p = fs::temp_directory_path() / ("ablate_cli_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}
// Runs `ablate ARGS`, returns the exit code; stdout+stderr in `output`.
int runAblate(const std::string& args, std::string& output) {
  const fs::path log = dir() / "log.txt";
  const std::string cmd = std::string(ABLATE_EXE) + " " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream f(log);
  output.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
}  // namespace

TEST(Cli, PhantomWritesWhatTheLibraryBuilds) {
  std::string out;
  const fs::path ct = dir() / "liver.nrrd", lab = dir() / "liver_labels.nii.gz";
  ASSERT_EQ(runAblate("phantom liver --out " + ct.string() + " --labels-out " + lab.string(), out),
            0)
      << out;
  EXPECT_THAT(out, HasSubstr("label 3: tumour"));
  const auto ph = ablate::phantoms::liverPhantom();
  const auto hu = ablate::io::readCt(ct);
  EXPECT_EQ(hu.grid(), ph.hu.grid());
  EXPECT_TRUE(std::equal(hu.values().begin(), hu.values().end(), ph.hu.values().begin()));
  const auto labels = ablate::io::readLabels(lab, hu.grid());
  EXPECT_TRUE(std::equal(labels.labels.values().begin(), labels.labels.values().end(),
                         ph.labels.values().begin()));
  EXPECT_EQ(runAblate("phantom blob --out " + (dir() / "x.nrrd").string(), out), 2);
  EXPECT_THAT(out, HasSubstr("unknown phantom \"blob\""));
}

TEST(Cli, PlantAddsALesionWithTheNextFreeLabel) {
  std::string out;
  const fs::path ct = dir() / "slab.nrrd", lab = dir() / "slab_labels.nrrd";
  ASSERT_EQ(
      runAblate("phantom slab --size 40 --out " + ct.string() + " --labels-out " + lab.string(),
                out),
      0)
      << out;
  const fs::path pct = dir() / "planted.nii.gz", plab = dir() / "planted_labels.nrrd";
  ASSERT_EQ(runAblate("plant " + ct.string() + " --labels " + lab.string() +
                          " --center 1,-2,0.5 --radii 8,6,5 --contrast -30 --out " + pct.string() +
                          " --labels-out " + plab.string(),
                      out),
            0)
      << out;
  EXPECT_THAT(out, HasSubstr("label 2"));  // slab uses 1
  const auto hu = ablate::io::readCt(pct);
  const auto labels = ablate::io::readLabels(plab, hu.grid());
  // The slab is a uniform 50 HU, so its median is 50 and the lesion's target 50 − 30 = 20 HU.
  // Labelled voxels lie inside the surface, where the 1.5 mm smoothstep weight is at least ½:
  // 50 − 30·w is in [20, 35]. At least 0.75 mm inside (ρ ≤ 1 − 0.75/5 over radii ≥ 5 mm), w = 1.
  std::size_t n = 0, deep = 0;
  for (std::size_t i = 0; i < hu.size(); ++i) {
    const glm::dvec3 q =
        (hu.grid().indexToWorld(glm::dvec3(hu.grid().indexOf(i))) - glm::dvec3(1, -2, 0.5)) /
        glm::dvec3(8, 6, 5);
    if (labels.labels[i] == 2) {
      ++n;
      EXPECT_GE(hu[i], 20);
      EXPECT_LE(hu[i], 35);
    }
    if (glm::length(q) <= 0.85) {
      ++deep;
      EXPECT_EQ(labels.labels[i], 2);
      EXPECT_EQ(hu[i], 20);
    }
  }
  EXPECT_GT(deep, 0U);
  EXPECT_NEAR(double(n), 4.0 / 3.0 * M_PI * 8 * 6 * 5, 200.0);
  EXPECT_NE(runAblate("plant " + ct.string() +
                          " --center 0,0,0 --radii 1,1 --out a.nrrd --labels-out b.nrrd",
                      out),
            0);
  EXPECT_THAT(out, HasSubstr("radii"));  // CLI11 names the option that needs three values
  EXPECT_EQ(runAblate("plant " + ct.string() + " --center 900,0,0 --radii 3,3,3 --out " +
                          pct.string() + " --labels-out " + plab.string(),
                      out),
            2);
  EXPECT_THAT(out, HasSubstr("outside the CT grid"));
}

TEST(Cli, RecordRefusesADeviceThatIsNotHidByName) {
  const fs::path scenario = fs::path(ABLATE_SOURCE_DIR) / "scenarios" / "hard-cube.json";
  for (const char* device : {"hidrec:/tmp/x.txt", "hidden", "tablet"}) {
    std::string out;
    const fs::path rec = dir() / "rec.jsonl";
    EXPECT_EQ(runAblate("record " + scenario.string() + " --device " + device + " --out " +
                            rec.string(), out),
              2)
        << device << ": " << out;
    EXPECT_THAT(out, HasSubstr("--device"));
    EXPECT_THAT(out, HasSubstr(std::string("got \"") + device + "\""));
    EXPECT_FALSE(fs::exists(rec)) << device;
  }
}

TEST(Cli, ConvertKeepsGeometry) {
  std::string out;
  const auto ph = ablate::phantoms::hardCubeInSoftCube(24);
  ablate::io::writeVolume(dir() / "cube.nrrd", ph.hu);
  ASSERT_EQ(
      runAblate("convert " + (dir() / "cube.nrrd").string() + " " + (dir() / "cube.nii").string(),
                out),
      0)
      << out;
  const auto back = ablate::io::readCt(dir() / "cube.nii");
  EXPECT_EQ(back.grid(), ph.hu.grid());
  EXPECT_TRUE(std::equal(back.values().begin(), back.values().end(), ph.hu.values().begin()));
  EXPECT_EQ(
      runAblate("convert " + (dir() / "missing.nii").string() + " " + (dir() / "o.nrrd").string(),
                out),
      2);
  EXPECT_THAT(out, HasSubstr("not found"));
}
