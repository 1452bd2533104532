// Safety interlock (with the mock), the scripted device, keyframe parsing, and recordings.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "ablate/devices/recording.hpp"
#include "ablate/devices/safety.hpp"
#include "ablate/devices/scripted.hpp"
#include "ablate/error.hpp"

using namespace ablate::devices;
using nlohmann::json;

namespace {

struct Guarded {
  MockDevice* mock;
  std::unique_ptr<SafetyInterlock> dev;
};
Guarded guarded(double staleAfterS = 0.2) {
  auto m = std::make_unique<MockDevice>("mock");
  auto* raw = m.get();
  return {raw, std::make_unique<SafetyInterlock>(std::move(m), SafetyConfig{staleAfterS})};
}

std::filesystem::path tempFile(const std::string& name) {
  return std::filesystem::path(ABLATE_BINARY_DIR) / ("devices_test_" + name);
}

std::string errorOf(const json& j) {
  try {
    (void)parseKeyframes(j, "device.keyframes");
  } catch (const ablate::InputError& e) {
    return e.what();
  }
  return "";
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool sameBits(const DeviceSample& a, const DeviceSample& b) {
  const auto& x = a.state;
  const auto& y = b.state;
  return sameBits(x.tipMm.x, y.tipMm.x) && sameBits(x.tipMm.y, y.tipMm.y) && sameBits(x.tipMm.z, y.tipMm.z) &&
         sameBits(x.orientation.w, y.orientation.w) && sameBits(x.orientation.x, y.orientation.x) &&
         sameBits(x.orientation.y, y.orientation.y) && sameBits(x.orientation.z, y.orientation.z) &&
         sameBits(x.powerW, y.powerW) && sameBits(x.timeS, y.timeS) && sameBits(a.lastInputS, b.lastInputS) &&
         a == b;
}

}  // namespace

TEST(Safety, EnergyOnlyWhileHeldAndFresh) {
  auto g = guarded();
  g.mock->next.state.energyOn = true;
  g.mock->next.lastInputS = 0.0;
  EXPECT_TRUE(g.dev->poll(0.0).state.energyOn);
  EXPECT_TRUE(g.dev->poll(0.2).state.energyOn);  // exactly at the limit: still fresh
  const auto stale = g.dev->poll(0.21);
  EXPECT_FALSE(stale.state.energyOn);
  EXPECT_EQ(stale.status, DeviceStatus::Timeout);
  ASSERT_EQ(g.dev->events().size(), 1U);
  EXPECT_NE(g.dev->events()[0].message.find("energy off: mock timed out (no input for 210 ms)"), std::string::npos)
      << g.dev->events()[0].message;
  // Input resumes with the switch still held: no energy until released and pressed again.
  g.mock->next.lastInputS = 0.3;
  EXPECT_FALSE(g.dev->poll(0.3).state.energyOn);
  EXPECT_EQ(g.dev->events().size(), 2U);
  g.mock->next.state.energyOn = false;
  g.mock->next.lastInputS = 0.31;
  EXPECT_FALSE(g.dev->poll(0.31).state.energyOn);
  g.mock->next.state.energyOn = true;
  g.mock->next.lastInputS = 0.32;
  EXPECT_TRUE(g.dev->poll(0.32).state.energyOn);
}

TEST(Safety, DisconnectTurnsEnergyOffAtOnceAndIsLogged) {
  std::vector<std::string> logged;
  auto m = std::make_unique<MockDevice>("pedal");
  auto* mock = m.get();
  SafetyInterlock dev(std::move(m), {}, [&](const SafetyEvent& e) { logged.push_back(e.message); });
  mock->next.state.energyOn = true;
  for (int i = 0; i < 5; ++i) {
    mock->next.lastInputS = 0.01 * i;
    EXPECT_TRUE(dev.poll(0.01 * i).state.energyOn);
  }
  mock->next.status = DeviceStatus::Disconnected;  // the very next tick
  const auto s = dev.poll(0.05);
  EXPECT_FALSE(s.state.energyOn);
  EXPECT_EQ(s.status, DeviceStatus::Disconnected);
  ASSERT_EQ(logged.size(), 1U);
  EXPECT_EQ(logged[0], "energy off: pedal disconnected");
  mock->next.status = DeviceStatus::Ok;  // replugged, pedal still down
  mock->next.lastInputS = 0.06;
  EXPECT_FALSE(dev.poll(0.06).state.energyOn);
  EXPECT_NE(logged.back().find("release and press again"), std::string::npos);
}

TEST(Safety, EndedAndBadConfig) {
  auto g = guarded();
  g.mock->next.state.energyOn = true;
  g.mock->next.status = DeviceStatus::Ended;
  EXPECT_FALSE(g.dev->poll(0.0).state.energyOn);
  EXPECT_THROW(SafetyInterlock(std::make_unique<MockDevice>(), SafetyConfig{0.0}), ablate::InputError);
}

TEST(Scripted, InterpolatesLinearTipAndSphericalOrientation) {
  const auto keys = parseKeyframes(json::parse(R"([
      {"timeS": 1.0, "tipMm": [0, 0, 0], "direction": [0, 0, 1], "energyOn": false, "powerW": 10},
      {"timeS": 3.0, "tipMm": [10, -20, 40], "direction": [1, 0, 0], "energyOn": true, "powerW": 50},
      {"timeS": 4.0, "tipMm": [10, -20, 40], "orientation": [0, 2, 0, 0]}])"),
                                   "k");
  ScriptedDevice dev(keys);
  const auto before = dev.poll(0.0);
  EXPECT_EQ(before.state.tipMm, glm::dvec3(0.0));
  const auto mid = dev.poll(2.0);
  EXPECT_NEAR(mid.state.tipMm.x, 5.0, 1e-12);
  EXPECT_NEAR(mid.state.tipMm.y, -10.0, 1e-12);
  EXPECT_NEAR(mid.state.tipMm.z, 20.0, 1e-12);
  // Halfway between +z and +x on the great circle (one rotation about y).
  const glm::dvec3 d = mid.state.direction();
  EXPECT_NEAR(d.x, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(d.y, 0.0, 1e-12);
  EXPECT_NEAR(d.z, std::sqrt(0.5), 1e-12);
  EXPECT_FALSE(mid.state.energyOn);
  EXPECT_EQ(mid.state.powerW, 10.0);
  EXPECT_EQ(mid.status, DeviceStatus::Ok);
  EXPECT_EQ(mid.lastInputS, 2.0);
  // A quarter of the way the angle is a quarter of 90 degrees (constant angular speed).
  const glm::dvec3 q = dev.poll(1.5).state.direction();
  EXPECT_NEAR(std::atan2(q.x, q.z), M_PI / 8, 1e-12);
  const auto k1 = dev.poll(3.0);
  EXPECT_TRUE(k1.state.energyOn);
  EXPECT_EQ(k1.state.powerW, 50.0);
  const auto after = dev.poll(10.0);  // past the end: the last keyframe holds
  EXPECT_NEAR(after.state.direction().z, -1.0, 1e-12);  // (0,1,0,0) after normalising: half a turn about x
}

TEST(KeyframeParser, ErrorsNameTheJsonPath) {
  const json ok = {{"timeS", 0.0}, {"tipMm", {0, 0, 0}}, {"direction", {0, 0, 1}}};
  json backwards = json::array({ok, ok, ok, ok});
  backwards[1]["timeS"] = 1.0;
  backwards[2]["timeS"] = 3.5;
  backwards[3]["timeS"] = 2.0;
  EXPECT_EQ(errorOf(backwards), "device.keyframes[3].timeS: time goes backwards (2 after 3.5)");
  json unknown = json::array({ok});
  unknown[0]["power"] = 3;
  EXPECT_EQ(errorOf(unknown).rfind("device.keyframes[0].power: unknown key", 0), 0U);
  json both = json::array({ok});
  both[0]["orientation"] = {1, 0, 0, 0};
  EXPECT_NE(errorOf(both).find("exactly one of direction or orientation"), std::string::npos);
  json tip = json::array({ok});
  tip[0]["tipMm"] = {1, 2};
  EXPECT_EQ(errorOf(tip), "device.keyframes[0].tipMm: expected an array of 3 numbers");
  json zeroDir = json::array({ok});
  zeroDir[0]["direction"] = {0, 0, 0};
  EXPECT_EQ(errorOf(zeroDir), "device.keyframes[0].direction: must not be zero");
  json power = json::array({ok});
  power[0]["powerW"] = -1;
  EXPECT_NE(errorOf(power).find("device.keyframes[0].powerW: must be >= 0 W"), std::string::npos);
  json energy = json::array({ok});
  energy[0]["energyOn"] = 1;
  EXPECT_EQ(errorOf(energy), "device.keyframes[0].energyOn: expected true or false");
  json same = json::array({ok, ok});
  EXPECT_NE(errorOf(same).find("device.keyframes[1].timeS: time does not advance"), std::string::npos);
  EXPECT_EQ(errorOf(json::array()), "device.keyframes: needs at least one keyframe");
  EXPECT_EQ(errorOf(json::object()), "device.keyframes: expected an array of keyframes");
  json missing = json::array({ok});
  missing[0].erase("timeS");
  EXPECT_EQ(errorOf(missing), "device.keyframes[0].timeS: missing");
  json quat = json::array({ok});
  quat[0].erase("direction");
  quat[0]["orientation"] = {0, 0, 0, 0};
  EXPECT_NE(errorOf(quat).find("device.keyframes[0].orientation:"), std::string::npos);
}

TEST(Recording, ReplaysBitForBit) {
  // Awkward doubles (not short decimals) so a lossy writer would show.
  std::vector<Keyframe> keys;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  for (int i = 0; i < 20; ++i) {
    Keyframe k;
    k.timeS = 0.37 * i + 1e-3 * u(rng) / 100.0;
    k.tipMm = {u(rng), u(rng), u(rng)};
    k.orientation = glm::normalize(glm::dquat(u(rng), u(rng), u(rng), u(rng)));
    k.energyOn = (i % 3) == 1;
    k.powerW = std::abs(u(rng)) / 3.0;
    keys.push_back(k);
  }
  const auto file = tempFile("replay.jsonl");
  std::vector<DeviceSample> live;
  {
    RecordingDevice rec(std::make_unique<SafetyInterlock>(std::make_unique<ScriptedDevice>(keys)), file);
    for (int i = 0; i <= 800; ++i) {
      live.push_back(rec.poll(i * 0.01));
    }
  }
  live.back().reports.push_back({1.25, {0x03, 0x90, 0xff}});  // raw reports round-trip too
  { Recorder r(file.string() + "2", "x"); r.write(live.back()); }
  const auto back = readRecording(file.string() + "2");
  ASSERT_EQ(back.samples.size(), 1U);
  EXPECT_EQ(back.samples[0].reports, live.back().reports);
  live.back().reports.clear();

  const auto rec = readRecording(file);
  EXPECT_EQ(rec.deviceName, "script");
  EXPECT_FALSE(rec.truncated);
  ASSERT_EQ(rec.samples.size(), live.size());
  ReplayDevice replay(rec);
  for (std::size_t i = 0; i < live.size(); ++i) {
    const auto s = replay.poll(double(i) * 0.01);
    ASSERT_TRUE(sameBits(s, live[i])) << "sample " << i;
  }
  const auto end = replay.poll(100.0);
  EXPECT_EQ(end.status, DeviceStatus::Ended);
  EXPECT_FALSE(end.state.energyOn);
}

TEST(Recording, ACrashLeavesAValidPrefix) {
  const auto file = tempFile("crash.jsonl");
  {
    Recorder r(file, "mock");
    DeviceSample s;
    for (int i = 0; i < 10; ++i) {
      s.state.timeS = i * 0.5;
      r.write(s);
    }
    // While the recorder is still open (no destructor flush), the file already holds every line.
    EXPECT_EQ(readRecording(file).samples.size(), 10U);
  }
  const auto size = std::filesystem::file_size(file);
  std::filesystem::resize_file(file, size - 7);  // a torn last line
  const auto cut = readRecording(file);
  EXPECT_TRUE(cut.truncated);
  EXPECT_EQ(cut.samples.size(), 9U);
  EXPECT_EQ(cut.samples.back().state.timeS, 4.0);
  {
    std::ofstream bad(file, std::ios::app);
    bad << "\n{\"t\": 1}\n";
  }
  try {
    (void)readRecording(file);
    FAIL() << "a malformed complete line must be an error";
  } catch (const ablate::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(":11: "), std::string::npos) << e.what();
  }
}

TEST(Recording, TissueEditsRoundTripBitForBitBetweenSamples) {
  const auto file = tempFile("edits.jsonl");
  const TissueEdit e{12.0, 2, 0.1 / 3.0, 1400.0 / 7.0};  // awkward doubles
  {
    Recorder r(file, "mock");
    DeviceSample s;
    r.write(s);
    r.write(e);
    s.state.timeS = 12.0;
    r.write(s);
  }
  const auto rec = readRecording(file);
  ASSERT_EQ(rec.samples.size(), 2U);  // the edit is no sample
  ASSERT_EQ(rec.tissueEdits.size(), 1U);
  EXPECT_EQ(rec.tissueEdits[0].timeS, e.timeS);
  EXPECT_EQ(rec.tissueEdits[0].tissueClass, e.tissueClass);
  EXPECT_EQ(rec.tissueEdits[0].attenuationPerMm, e.attenuationPerMm);
  EXPECT_EQ(rec.tissueEdits[0].thresholdJPerMl, e.thresholdJPerMl);
  {
    std::ofstream bad(file, std::ios::app);
    bad << "{\"t\":3.0,\"tissueEdit\":{\"class\":1}}\n";
  }
  try {
    (void)readRecording(file);
    FAIL() << "a tissue edit without its values must be an error";
  } catch (const ablate::InputError& e2) {
    EXPECT_NE(std::string(e2.what()).find(":5: "), std::string::npos) << e2.what();
    EXPECT_NE(std::string(e2.what()).find("tissue edit"), std::string::npos) << e2.what();
  }
}
