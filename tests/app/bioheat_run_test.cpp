// The bioheat tier in the runner (issue 17): the physics key, validation against published
// behaviour (zones level off with perfusion, in vivo against ex vivo energy per ablated mL,
// the viable cuff beside a 5 mm vessel) and determinism (1 and 2 threads, replay).
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "scenario.hpp"
#include "session.hpp"

using namespace ablate;
using namespace ablate::app;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json library(const std::string& name) {
  return json::parse(std::ifstream(fs::path(ABLATE_SOURCE_DIR) / "scenarios" / name));
}

// A library scenario as JSON, with the model (and perfusion) set, parsed as if it lay in
// scenarios/ (so relative paths resolve).
Scenario variant(json j, const std::string& model, bool perfusion = true) {
  j["physics"] = {{"model", model}};
  if (model == "bioheat") {
    j["physics"]["perfusion"] = perfusion;
  }
  j.erase("render");
  return parseScenario(j, fs::path(ABLATE_SOURCE_DIR) / "scenarios" / "variant.json");
}

json runFor(const Scenario& s, double durationS, int threads = 1) {
  RunOptions o;
  o.writeOutputs = false;
  o.durationS = durationS;
  o.threads = threads;
  o.renderSizePx = 16;
  return runScenario(s, std::move(o)).report;
}

// A smaller liver-rf: 64³ voxels of 1.5 mm, a 10 mm tumour, the needle through its centre.
json smallRf(double gapMm = 5.0, double vesselRadiusMm = 3.0) {
  json j = library("liver-rf.json");
  j["volume"] = {{"phantom", "liver"},         {"sizeVoxels", 64},
                 {"spacingMm", 1.5},           {"tumourRadiusMm", 10.0},
                 {"vesselRadiusMm", vesselRadiusMm}, {"vesselGapMm", gapMm}};
  // The tumour centre of the 64-voxel phantom: liver centre (-0.12 e, 0, 0) + (0.02, -0.03,
  // 0.04) e with e = 96 mm; the 20 mm active tip ends 10 mm beyond it along +z.
  const double e = 96.0;
  const std::array<double, 3> c = {-0.10 * e, -0.03 * e, 0.04 * e};
  for (auto& k : j["device"]["keyframes"]) {
    k["tipMm"] = {c[0], c[1], c[2] + 10.0};
  }
  j.erase("score");
  j["score"] = {{"tumour", "tumour"}, {"critical", {"vessel"}}};
  return j;
}

}  // namespace

TEST(BioheatRun, ZoneLevelsOffWithPerfusionButNotUnderTheEnergyModel) {
  const json j = smallRf();
  const Scenario bio = variant(j, "bioheat");
  const double bio12 = runFor(bio, 720.0).at("ablatedMl").get<double>();
  const double bio24 = runFor(bio, 1440.0).at("ablatedMl").get<double>();
  const Scenario energy = variant(j, "energy");
  const double e12 = runFor(energy, 720.0).at("ablatedMl").get<double>();
  const double e24 = runFor(energy, 1440.0).at("ablatedMl").get<double>();
  std::printf("ablated mL 12 / 24 min: bioheat %.2f / %.2f (x%.2f), energy %.2f / %.2f (x%.2f)\n",
              bio12, bio24, bio24 / bio12, e12, e24, e24 / e12);
  ASSERT_GT(bio12, 1.0);
  EXPECT_LE(bio24 / bio12, 1.3);
  EXPECT_GT(e24 / e12, 1.6);
  EXPECT_LT(e24 / e12, 2.4);
}

TEST(BioheatRun, InVivoTakesMoreEnergyPerAblatedMlThanExVivoAsSong2015) {
  const json j = smallRf();
  const json inVivo = runFor(variant(j, "bioheat", true), 720.0);
  const json exVivo = runFor(variant(j, "bioheat", false), 720.0);
  const double kjPerMlIn = inVivo.at("thermal").at("deliveredJ").get<double>() / 1000.0 /
                           inVivo.at("ablatedMl").get<double>();
  const double kjPerMlEx = exVivo.at("thermal").at("deliveredJ").get<double>() / 1000.0 /
                           exVivo.at("ablatedMl").get<double>();
  const double ratio = kjPerMlIn / kjPerMlEx;
  const double song = 4.6 / 1.24;  // physics-anchors.md: Song 2015, in vivo / ex vivo
  std::printf("kJ per ablated mL: in vivo %.2f, ex vivo %.2f, ratio %.2f (Song 2015: %.2f)\n",
              kjPerMlIn, kjPerMlEx, ratio, song);
  EXPECT_GT(ratio, song / 1.5);
  EXPECT_LT(ratio, song * 1.5);
}

namespace {
// Tumour voxels whose centre lies within 2 mm of a vessel voxel's, in the active tip's z
// range, and how many of them are not ablated.
std::pair<int, int> cuffBesideVessel(const Scenario& s) {
  SessionOptions so;
  Session session(s, std::move(so));
  for (std::int64_t k = 0; k < session.stepsTotal(); ++k) {
    (void)session.stepper().step();
  }
  const Case& c = session.scenarioCase();
  const Grid& g = c.ct.grid();
  const int vessel = 4;
  const int reach = int(std::ceil(2.0 / g.spacingMm.x));
  int near = 0;
  int viable = 0;
  for (int z = reach; z < g.size.z - reach; ++z) {
    for (int y = reach; y < g.size.y - reach; ++y) {
      for (int x = reach; x < g.size.x - reach; ++x) {
        const std::size_t v = g.linear(x, y, z);
        if (c.labels[v] != c.tumourLabel) {
          continue;
        }
        bool close = false;
        for (int dz = -reach; dz <= reach && !close; ++dz) {
          for (int dy = -reach; dy <= reach && !close; ++dy) {
            for (int dx = -reach; dx <= reach && !close; ++dx) {
              const double d = glm::length(glm::dvec3(dx, dy, dz) * g.spacingMm);
              close = d <= 2.0 && c.labels[g.linear(x + dx, y + dy, z + dz)] == vessel;
            }
          }
        }
        if (close) {
          ++near;
          viable += session.state().ablated(v) ? 0 : 1;
        }
      }
    }
  }
  return {near, viable};
}
}  // namespace

TEST(BioheatRun, AViableCuffSurvivesBesideA5MmVesselUnderBioheatOnly) {
  const json j = smallRf(0.0, 2.5);  // the tumour touches a 5 mm vessel
  const auto [nearBio, viableBio] = cuffBesideVessel(variant(j, "bioheat"));
  const auto [nearEnergy, viableEnergy] = cuffBesideVessel(variant(j, "energy"));
  std::printf("tumour voxels within 2 mm of the vessel: %d; viable: bioheat %d, energy %d\n",
              nearBio, viableBio, viableEnergy);
  ASSERT_GT(nearBio, 10);
  EXPECT_EQ(nearBio, nearEnergy);
  EXPECT_GT(viableBio, nearBio / 4);
  EXPECT_EQ(viableEnergy, 0);
}

TEST(BioheatRun, OneAndTwoThreadsAndARepeatGiveTheSameStateHash) {
  const Scenario s = variant(smallRf(), "bioheat");
  const json a = runFor(s, 120.0, 1);
  const json b = runFor(s, 120.0, 2);
  const json c = runFor(s, 120.0, 1);
  EXPECT_EQ(a.at("stateHash"), b.at("stateHash"));
  EXPECT_EQ(a.at("stateHash"), c.at("stateHash"));
  // The bioheat state is part of the hash: the same zone with another body temperature
  // changes it.
  json j = smallRf();
  j["physics"] = {{"model", "bioheat"}, {"bodyTemperatureC", 36.5}};
  j.erase("render");
  const json d = runFor(parseScenario(j, fs::path(ABLATE_SOURCE_DIR) / "scenarios" / "v.json"), 120.0);
  EXPECT_NE(a.at("stateHash"), d.at("stateHash"));
  EXPECT_GT(a.at("thermal").at("deliveredJ").get<double>(), 0.0);
  const double delivered = a.at("thermal").at("deliveredJ").get<double>();
  EXPECT_NEAR(a.at("thermal").at("imbalanceJ").get<double>(), 0.0, 1e-9 * delivered);
}

TEST(BioheatRun, PhysicsKeyIsParsedAndCheckedWithItsPath) {
  json j = smallRf();
  j.erase("physics");
  EXPECT_EQ(parseScenario(j, "a.json").physics.model, PhysicsModel::Energy);
  j["physics"] = {{"model", "bioheat"}, {"damage", "cem43"}, {"perfusion", false}};
  const Scenario s = parseScenario(j, "a.json");
  EXPECT_EQ(s.physics.model, PhysicsModel::Bioheat);
  EXPECT_EQ(s.physics.damage, DamageModel::Cem43);
  EXPECT_FALSE(s.physics.perfusion);
  j["physics"]["model"] = "pennes";
  try {
    (void)parseScenario(j, "a.json");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a.json: physics.model: unknown value"), std::string::npos)
        << e.what();
  }
  j["physics"] = {{"model", "bioheat"}};
  j["tissues"] = {{"preset", "rf-liver"},
                  {"rules", {{{"name", "liver"}, {"label", "liver"}, {"attenuationPerMm", 0.25},
                              {"thresholdJPerMl", 1400}, {"conductivityWPerMK", -1}}}}};
  try {
    (void)parseScenario(j, "a.json");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tissues.rules[0].conductivityWPerMK"), std::string::npos)
        << e.what();
  }
  // A rule no thermal preset fits is an error under bioheat only, naming its .thermal.
  j["tissues"]["rules"][0] = {{"name", "gel"}, {"huRange", {-20, 20}}, {"attenuationPerMm", 0.25},
                              {"thresholdJPerMl", 1400}};
  const Scenario gel = parseScenario(j, "a.json");
  try {
    (void)loadCase(gel);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tissues.rules[0].thermal"), std::string::npos)
        << e.what();
  }
  j["physics"] = {{"model", "energy"}};
  EXPECT_NO_THROW((void)loadCase(parseScenario(j, "a.json")));
}
