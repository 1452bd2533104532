// The rf-liver preset's calibration, checked by simulation: a 20 mm active tip at 50 W for
// 12 minutes in homogeneous liver-like tissue ablates a 3 cm zone (a 3 cm sphere is 14.1 mL).
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>

#include "scenario.hpp"
#include "session.hpp"

namespace fs = std::filesystem;

TEST(Calibration, RfLiverMakesAThreeCentimetreZoneInTwelveMinutesAtFiftyWatts) {
  const fs::path dir =
      fs::temp_directory_path() / ("ablate_calibration_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "cal.json") << R"({
    "volume": {"phantom": "slab", "sizeVoxels": 80, "spacingMm": 1.0},
    "tissues": {"preset": "rf-liver"},
    "beam": {"type": "needle", "tipLengthMm": 20.0, "rays": 2048},
    "device": {"type": "scripted", "keyframes": [{"timeS": 0, "tipMm": [0, 0, 10], "direction": [0, 0, 1], "energyOn": true, "powerW": 50}]},
    "simulation": {"dtS": 4.0, "durationS": 720.0}})";
  ablate::app::RunOptions o;
  o.writeOutputs = false;
  o.threads = 2;
  const auto r =
      ablate::app::runScenario(ablate::app::parseScenario(dir / "cal.json"), std::move(o));
  const double sphereMl = 4.0 / 3.0 * std::numbers::pi * 1.5 * 1.5 * 1.5;
  EXPECT_NEAR(r.report.at("ablatedMl").get<double>() / sphereMl, 1.0, 0.1) << r.summary;
  fs::remove_all(dir);
}
