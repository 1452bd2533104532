// NeedleTrack against closed-form geometry: a slab body in air holding cylinders along y.
#include "ablate/needle.hpp"

#include <cmath>
#include <bit>
#include <cstdint>
#include <numbers>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ablate/error.hpp"

namespace ablate {
namespace {

constexpr double kH = 1.0;      // voxel size, mm
constexpr int kN = 64;          // voxels per axis; world x = i·kH (origin 0)
constexpr int kSkinK = 10;      // body (40 HU, label 1) for k >= kSkinK: skin plane z = 9.5 mm
constexpr double kR = 7.6;      // cylinder radius, mm (off the voxel lattice)
struct AxisXZ {
  double x;
  double z;
};
constexpr AxisXZ kVessel{32.0, 32.0};  // cylinder axes along y through (x, z)
constexpr AxisXZ kBowel{12.0, 32.0};

struct Body {
  HuVolume hu;
  LabelVolume labels;
  std::map<std::string, int> names{{"body", 1}, {"vessel", 2}, {"bowel", 3}};
};

Body makeBody() {
  Grid g;
  g.size = glm::ivec3(kN);
  g.spacingMm = glm::dvec3(kH);
  Body b{HuVolume(g, std::int16_t{-1000}), LabelVolume(g, std::uint8_t{0}), {}};
  b.names = {{"body", 1}, {"vessel", 2}, {"bowel", 3}};
  for (int k = kSkinK; k < kN; ++k) {
    for (int j = 0; j < kN; ++j) {
      for (int i = 0; i < kN; ++i) {
        const auto inCyl = [&](const AxisXZ& c) {
          return std::hypot(i * kH - c.x, k * kH - c.z) <= kR;
        };
        b.hu.at(i, j, k) = 40;
        b.labels.at(i, j, k) = inCyl(kVessel) ? 2 : (inCyl(kBowel) ? 3 : 1);
      }
    }
  }
  return b;
}

const Body& body() {
  static const Body b = makeBody();
  return b;
}

NeedleTrack makeTrack(const NeedleSettings& s = {},
                      const std::vector<std::string>& critical = {"vessel"}) {
  return NeedleTrack(body().hu, &body().labels, body().names, critical, s);
}

bool sameBits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
bool sameBits(const glm::dvec3& a, const glm::dvec3& b) {
  return sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z);
}
bool sameBits(const glm::dquat& a, const glm::dquat& b) {
  return sameBits(a.w, b.w) && sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z);
}

ToolState pose(glm::dvec3 tipMm, glm::dvec3 dir, double timeS = 0.0) {
  ToolState t;
  t.tipMm = tipMm;
  t.orientation = orientationFromDirection(dir);
  t.timeS = timeS;
  return t;
}

// Advances the tip from `fromMm` along dir in 0.5 mm steps to depth `toDepthMm`.
double advance(NeedleTrack& track, glm::dvec3 fromMm, glm::dvec3 dir, double toDepthMm,
               double timeS = 0.0) {
  dir = glm::normalize(dir);
  for (int n = 0; 0.5 * n <= toDepthMm + 1e-9; ++n) {
    track.update(pose(fromMm + (0.5 * n) * dir, dir, timeS));
    timeS += 0.1;
  }
  return timeS;
}

TEST(Needle, SkinEntryIsTheFaceOfTheFirstBodyVoxelAlongTheShaft) {
  NeedleTrack track = makeTrack();
  advance(track, {20.0, 20.0, 2.0}, {0.0, 0.0, 1.0}, 20.0);
  const NeedleReport r = track.report();
  ASSERT_TRUE(r.entryMm.has_value());
  EXPECT_NEAR(r.entryMm->z, kSkinK * kH - 0.5 * kH, 1e-9);
  EXPECT_NEAR(r.entryMm->x, 20.0, 1e-9);
  EXPECT_EQ(r.insertions, 1);
  EXPECT_EQ(r.repositionings, 0);
  EXPECT_NEAR(r.trackLengthMm, 22.0 - 9.5, 1e-9);
}

TEST(Needle, LengthInsideACylinderIsItsChordWithinOneVoxel) {
  {
    NeedleTrack track = makeTrack();  // straight down through the axis: chord 2R
    advance(track, {kVessel.x, 20.0, 2.0}, {0.0, 0.0, 1.0}, 50.0);
    EXPECT_NEAR(track.report().structuresCrossed.at("vessel"), 2.0 * kR, kH);
  }
  {
    const double a = 30.0 * std::numbers::pi / 180.0;  // tilted along the axis: 2R / cos a
    const glm::dvec3 dir(0.0, std::sin(a), std::cos(a));
    const glm::dvec3 hit(kVessel.x, 30.0, kVessel.z);
    NeedleTrack track = makeTrack();
    advance(track, hit - 30.0 * dir, dir, 50.0);
    EXPECT_NEAR(track.report().structuresCrossed.at("vessel"), 2.0 * kR / std::cos(a), kH);
  }
}

TEST(Needle, LengthIsTheLongestShaftOfTheInsertionNotTheSumOfPoses) {
  NeedleTrack track = makeTrack();
  const glm::dvec3 from(kVessel.x, 20.0, 2.0);
  advance(track, from, {0.0, 0.0, 1.0}, 50.0);
  const double once = track.report().structuresCrossed.at("vessel");
  // Back out half way and in again along the same track: the same hole, the same length.
  for (int n = 100; n >= 50; --n) {
    track.update(pose(from + glm::dvec3(0.0, 0.0, 0.5 * n), {0.0, 0.0, 1.0}));
  }
  advance(track, from + glm::dvec3(0.0, 0.0, 25.0), {0.0, 0.0, 1.0}, 25.0);
  EXPECT_EQ(track.report().structuresCrossed.at("vessel"), once);
  EXPECT_EQ(track.report().insertions, 1);
}

// Inserts straight down at (20, 20) to the tip z = 32 with a 2 mm tolerance, then moves the
// tip sideways by dxMm keeping the direction.
NeedleUpdate slipBy(NeedleTrack& track, double dxMm) {
  advance(track, {20.0, 20.0, 2.0}, {0.0, 0.0, 1.0}, 30.0);
  return track.update(pose({20.0 + dxMm, 20.0, 32.0}, {0.0, 0.0, 1.0}));
}
NeedleSettings tolerance2Mm() {
  NeedleSettings s;
  s.lateralToleranceMm = 2.0;
  return s;
}

TEST(Needle, LateralSlipBeyondToleranceIsOneReinsertion) {
  NeedleTrack track = makeTrack(tolerance2Mm());
  const NeedleUpdate u = slipBy(track, 3.0);
  const NeedleReport r = track.report();
  EXPECT_EQ(r.insertions, 2);
  EXPECT_EQ(r.repositionings, 1);
  ASSERT_TRUE(r.entryMm.has_value());
  EXPECT_NEAR(r.entryMm->x, 23.0, 1e-9);
  ASSERT_FALSE(u.events.empty());
  EXPECT_EQ(u.events.front().kind, NeedleEventKind::Reinsertion);
}

TEST(Needle, LateralSlipWithinToleranceIsSnappedBackAndCountsNothing) {
  NeedleTrack track = makeTrack(tolerance2Mm());
  const NeedleUpdate u = slipBy(track, 1.0);
  EXPECT_TRUE(u.events.empty());
  EXPECT_NEAR(u.tool.tipMm.x, 20.0, 1e-9);
  EXPECT_NEAR(u.tool.tipMm.z, 32.0, 1e-9);
  EXPECT_EQ(track.report().insertions, 1);
  EXPECT_EQ(track.report().repositionings, 0);
}

TEST(Needle, PivotBeyondTheLimitIsClampedToTheCone) {
  NeedleSettings s;
  s.maxPivotDeg = 20.0;
  NeedleTrack track = makeTrack(s);
  advance(track, {45.0, 20.0, 2.0}, {0.0, 0.0, 1.0}, 30.0);  // clear of both cylinders
  const glm::dvec3 entry = *track.report().entryMm;
  const auto tilted = [](double deg) {
    const double a = deg * std::numbers::pi / 180.0;
    return glm::dvec3(std::sin(a), 0.0, std::cos(a));
  };
  const NeedleUpdate u = track.update(pose(entry + 25.0 * tilted(40.0), tilted(40.0), 1.0));
  const double gotDeg =
      std::acos(glm::dot(glm::normalize(u.tool.direction()), glm::dvec3(0.0, 0.0, 1.0))) * 180.0 /
      std::numbers::pi;
  EXPECT_NEAR(gotDeg, 20.0, 1e-9);
  EXPECT_NEAR(glm::length(u.tool.tipMm - (entry + 25.0 * tilted(20.0))), 0.0, 1e-9);
  ASSERT_EQ(u.events.size(), 1U);
  EXPECT_EQ(u.events[0].kind, NeedleEventKind::PivotClamped);
  EXPECT_NEAR(u.events[0].requestedPivotDeg, 40.0, 1e-9);
  // Within the cone the pose passes: 15 degrees stays 15.
  const NeedleUpdate v = track.update(pose(entry + 25.0 * tilted(15.0), tilted(15.0), 2.0));
  EXPECT_TRUE(v.events.empty());
  EXPECT_NEAR(glm::length(v.tool.direction() - tilted(15.0)), 0.0, 1e-12);
  EXPECT_EQ(track.report().insertions, 1);
}

TEST(Needle, CriticalPuncturesCountCriticalLabelsOnly) {
  {
    NeedleTrack track = makeTrack();  // through the bowel (not critical)
    advance(track, {kBowel.x, 20.0, 2.0}, {0.0, 0.0, 1.0}, 50.0);
    const NeedleReport r = track.report();
    EXPECT_GT(r.structuresCrossed.at("bowel"), 10.0);
    EXPECT_EQ(r.criticalPunctures, 0);
    EXPECT_TRUE(r.punctures.empty());
  }
  {
    NeedleTrack track = makeTrack();  // through the vessel (critical), then back and again
    const glm::dvec3 from(kVessel.x, 20.0, 2.0);
    advance(track, from, {0.0, 0.0, 1.0}, 40.0, 0.0);
    advance(track, from + glm::dvec3(0.0, 0.0, 20.0), {0.0, 0.0, 1.0}, 20.0, 10.0);
    const NeedleReport r = track.report();
    EXPECT_EQ(r.criticalPunctures, 1);
    ASSERT_EQ(r.punctures.size(), 1U);
    EXPECT_EQ(r.punctures[0].structure, "vessel");
    // The vessel's first voxel (k = 25) begins at z = 24.5; the tip is past it at z = 25,
    // 46 steps of 0.5 mm from z = 2 at 0.1 s each.
    EXPECT_NEAR(r.punctures[0].timeS, 4.6, 1e-9);
    EXPECT_NEAR(r.punctures[0].pointMm.z, 24.5, 1e-9);
  }
}

TEST(Needle, ControlScansAreCountedAndDosedFromTheStatedValues) {
  NeedleSettings s;
  s.ctdiVolMGy = 10.0;
  s.scanSlices = 5;
  s.scanSliceThicknessMm = 3.0;
  s.scanButtonMask = 0x2;
  NeedleTrack track = makeTrack(s);
  advance(track, {20.0, 20.0, 2.0}, {0.0, 0.0, 1.0}, 28.0);  // tip at z = 30
  const ControlScan a = track.requestScan(3.0);
  EXPECT_NEAR(a.slabLengthMm, 15.0, 1e-12);
  EXPECT_NEAR(a.dlpMGyCm, 15.0, 1e-12);  // 10 mGy · 1.5 cm
  EXPECT_NEAR(a.fromMm, 22.5, 1e-9);
  EXPECT_NEAR(a.toMm, 37.5, 1e-9);
  EXPECT_EQ(a.firstSlice, 23);
  EXPECT_EQ(a.lastSlice, 37);
  EXPECT_TRUE(a.inserted);
  // A button held over three poses is one scan (rising edge), released and pressed is another.
  for (int i = 0; i < 3; ++i) {
    ToolState t = pose({20.0, 20.0, 30.0}, {0.0, 0.0, 1.0}, 4.0 + i);
    t.buttons = 0x3;
    track.update(t);
  }
  track.update(pose({20.0, 20.0, 30.0}, {0.0, 0.0, 1.0}, 8.0));
  ToolState t = pose({20.0, 20.0, 30.0}, {0.0, 0.0, 1.0}, 9.0);
  t.buttons = 0x2;
  const NeedleUpdate u = track.update(t);
  ASSERT_EQ(u.events.size(), 1U);
  EXPECT_EQ(u.events[0].kind, NeedleEventKind::ControlScan);
  const NeedleReport r = track.report();
  EXPECT_EQ(r.controlScans, 3);
  ASSERT_EQ(r.scans.size(), 3U);
  EXPECT_NEAR(r.doseLengthProductMGyCm, 45.0, 1e-9);
  EXPECT_EQ(track.lastScan()->timeS, 9.0);
}

// A sequence touching every branch: entry, pivot clamp, slip, withdrawal, re-entry, scans.
NeedleReport script(NeedleTrack& track, std::vector<NeedleUpdate>& out) {
  const glm::dvec3 z(0.0, 0.0, 1.0);
  for (int i = 0; i <= 120; ++i) {
    const double t = 0.05 * i;
    const double depth = i < 60 ? 0.5 * i : 60.0 - 0.5 * i;
    const glm::dvec3 dir = glm::normalize(glm::dvec3(0.0, 0.004 * i, 1.0));
    ToolState p = pose(glm::dvec3(kVessel.x + (i == 70 ? 4.0 : 0.0), 20.0, 2.0) + depth * dir,
                       dir, t);
    p.energyOn = i > 50;
    p.buttons = (i % 25 == 0) ? 1U : 0U;
    out.push_back(track.update(p));
    if (i == 33) {
      track.requestScan(t);
    }
  }
  return track.report();
}

TEST(Needle, TheSameSequenceGivesIdenticalResults) {
  NeedleSettings s;
  s.scanButtonMask = 1;
  s.maxPivotDeg = 3.0;
  NeedleTrack a = makeTrack(s);
  NeedleTrack b = makeTrack(s);
  std::vector<NeedleUpdate> ua;
  std::vector<NeedleUpdate> ub;
  const NeedleReport ra = script(a, ua);
  const NeedleReport rb = script(b, ub);
  EXPECT_EQ(ra, rb);
  ASSERT_EQ(ua.size(), ub.size());
  for (std::size_t i = 0; i < ua.size(); ++i) {
    EXPECT_TRUE(sameBits(ua[i].tool.tipMm, ub[i].tool.tipMm));
    EXPECT_TRUE(sameBits(ua[i].tool.orientation, ub[i].tool.orientation));
    EXPECT_EQ(ua[i].events, ub[i].events);
    EXPECT_EQ(ua[i].ahead, ub[i].ahead);
  }
  // The script exercises what it claims to.
  EXPECT_GE(ra.insertions, 2);
  EXPECT_GE(ra.repositionings, 1);
  EXPECT_GE(ra.criticalPunctures, 1);
  EXPECT_EQ(ra.controlScans, 6);
  ASSERT_TRUE(ra.timeToFirstEnergyS.has_value());
  EXPECT_NEAR(*ra.timeToFirstEnergyS, 51 * 0.05, 1e-12);
}

TEST(Needle, UnconstrainedPosesPassThroughBitForBit) {
  NeedleSettings s;
  s.constrained = false;
  NeedleTrack track = makeTrack(s);
  for (int i = 0; i <= 80; ++i) {
    const glm::dvec3 dir = glm::normalize(glm::dvec3(std::sin(0.1 * i), 0.2, 1.0));
    ToolState p = pose(glm::dvec3(30.0 + 3.0 * std::cos(0.3 * i), 20.0, 0.6 * i), dir, 0.1 * i);
    p.powerW = 0.5 * i;
    p.buttons = std::uint32_t(i);
    const NeedleUpdate u = track.update(p);
    EXPECT_TRUE(sameBits(u.tool.tipMm, p.tipMm));
    EXPECT_TRUE(sameBits(u.tool.orientation, p.orientation));
    EXPECT_TRUE(sameBits(u.tool.powerW, p.powerW) && sameBits(u.tool.timeS, p.timeS));
    EXPECT_EQ(u.tool, p);
  }
  const NeedleReport r = track.report();
  EXPECT_EQ(r.insertions, 1);  // measured, not constrained: one skin entry, no slips
  EXPECT_EQ(r.repositionings, 0);
  EXPECT_GT(r.structuresCrossed.at("body"), 0.0);
}

TEST(Needle, WithdrawalOutOfTheSkinEndsTheInsertion) {
  NeedleTrack track = makeTrack();
  const glm::dvec3 from(20.0, 20.0, 2.0);
  advance(track, from, {0.0, 0.0, 1.0}, 20.0);
  const NeedleUpdate out = track.update(pose({20.0, 20.0, 5.0}, {0.0, 0.0, 1.0}));
  ASSERT_EQ(out.events.size(), 1U);
  EXPECT_EQ(out.events[0].kind, NeedleEventKind::Withdrawal);
  EXPECT_FALSE(track.pose().inserted);
  advance(track, from, {0.0, 0.0, 1.0}, 20.0);
  EXPECT_EQ(track.report().insertions, 2);
  EXPECT_EQ(track.report().repositionings, 0);  // a new puncture, not a slip
}

TEST(Needle, SkinLabelSetsTheSurfaceInsteadOfHu) {
  NeedleSettings s;
  s.skinHu.reset();
  s.skinLabel = "vessel";  // the "body" is the vessel: entry at its top face
  NeedleTrack track = makeTrack(s);
  advance(track, {kVessel.x, 20.0, 2.0}, {0.0, 0.0, 1.0}, 30.0);
  ASSERT_TRUE(track.report().entryMm.has_value());
  EXPECT_NEAR(track.report().entryMm->z, 24.5, 1e-9);
}

TEST(Needle, PlannedTrackWarnsOfACriticalStructureAhead) {
  NeedleTrack track = makeTrack();
  advance(track, {kVessel.x, 20.0, 2.0}, {0.0, 0.0, 1.0}, 12.0);  // tip at z = 14
  const std::optional<CriticalAhead> ahead = track.lookAhead(20.0);
  ASSERT_TRUE(ahead.has_value());
  EXPECT_EQ(ahead->structure, "vessel");
  EXPECT_NEAR(ahead->distanceMm, 24.5 - 14.0, 1e-9);
  EXPECT_FALSE(track.lookAhead(5.0).has_value());
  NeedleTrack aside = makeTrack();
  advance(aside, {50.0, 20.0, 2.0}, {0.0, 0.0, 1.0}, 12.0);
  EXPECT_FALSE(aside.lookAhead(40.0).has_value());
}

TEST(Needle, BadSettingsNameTheirField) {
  const auto whereOf = [](auto make) -> std::string {
    try {
      make();
    } catch (const InputError& e) {
      return e.where();
    }
    return "no error";
  };
  NeedleSettings s;
  s.lateralToleranceMm = -1.0;
  EXPECT_EQ(whereOf([&] { s.validate(); }), "needle.lateralToleranceMm");
  EXPECT_EQ(whereOf([&] { s.validate("case.json: needle"); }),
            "case.json: needle.lateralToleranceMm");
  s = {};
  s.maxPivotDeg = 120.0;
  EXPECT_EQ(whereOf([&] { s.validate(); }), "needle.maxPivotDeg");
  s = {};
  s.skinLabel = "body";  // and skinHu still set
  EXPECT_EQ(whereOf([&] { s.validate(); }), "needle.skinLabel");
  s = {};
  s.scanSlices = 0;
  EXPECT_EQ(whereOf([&] { makeTrack(s); }), "needle.scanSlices");
  s = {};
  s.skinHu.reset();
  s.skinLabel = "skin";
  EXPECT_EQ(whereOf([&] { makeTrack(s); }), "needle.skinLabel");
  EXPECT_EQ(whereOf([&] { makeTrack({}, {"vessel", "aorta"}); }), "score.critical[1]");
  EXPECT_EQ(whereOf([&] {
              NeedleTrack(body().hu, &body().labels, body().names, {}, NeedleSettings{},
                          "case.json");
            }),
            "no error");
}

}  // namespace
}  // namespace ablate
