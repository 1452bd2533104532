#include "ablate/beam.hpp"

#include <cmath>
#include <numeric>

#include <gtest/gtest.h>
#include <glm/glm.hpp>

#include "ablate/error.hpp"
#include "engine_test_util.hpp"

using namespace ablate;
using ablate::testing::poseAt;

namespace {
double totalEnergy(const std::vector<Ray>& rays) {
  return std::accumulate(rays.begin(), rays.end(), 0.0,
                         [](double s, const Ray& r) { return s + r.energyJ; });
}
std::vector<BeamSpec> allBeams() {
  std::vector<BeamSpec> v;
  BeamSpec p;
  p.shape = ParallelBeam{ApertureShape::Disk, 3.0};
  p.raySpacingMm = 0.5;
  v.push_back(p);
  BeamSpec sq = p;
  sq.shape = ParallelBeam{ApertureShape::Square, 2.0};
  v.push_back(sq);
  BeamSpec c;
  c.shape = ConeBeam{2.0, 15.0};
  c.raySpacingMm = 0.5;
  c.profile = Profile::Gaussian;
  c.sigmaMm = 1.0;
  v.push_back(c);
  BeamSpec pc;
  pc.shape = ConeBeam{0.0, 20.0};
  pc.rays = 200;
  v.push_back(pc);
  BeamSpec f;
  f.shape = FocusedBeam{10.0, 30.0};
  f.raySpacingMm = 1.0;
  v.push_back(f);
  BeamSpec n;
  n.shape = NeedleBeam{10.0};
  n.rays = 300;
  n.profile = Profile::Gaussian;
  n.sigmaDeg = 30.0;
  v.push_back(n);
  return v;
}
}  // namespace

TEST(Beam, EveryTypeSplitsTheStepEnergyOverUnitRays) {
  const ToolState pose = poseAt({1, 2, 3}, {0.2, -0.3, 1.0});
  for (const BeamSpec& b : allBeams()) {
    const auto rays = castRays(b, pose, 12.5);
    ASSERT_FALSE(rays.empty()) << beamTypeName(b.shape);
    EXPECT_NEAR(totalEnergy(rays), 12.5, 1e-12) << beamTypeName(b.shape);
    for (const Ray& r : rays) {
      EXPECT_NEAR(glm::length(r.direction), 1.0, 1e-12);
      EXPECT_GT(r.energyJ, 0.0);
    }
  }
}

TEST(Beam, RaysAreAPureFunctionOfSpecAndPose) {
  const ToolState pose = poseAt({1, 2, 3}, {1, 1, 0});
  for (const BeamSpec& b : allBeams()) {
    const auto a = castRays(b, pose, 1.0);
    const auto c = castRays(b, pose, 1.0);
    ASSERT_EQ(a.size(), c.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].originMm, c[i].originMm);
      EXPECT_EQ(a[i].direction, c[i].direction);
      EXPECT_EQ(a[i].energyJ, c[i].energyJ);
    }
  }
}

TEST(Beam, ParallelDiskApertureCountAndGeometry) {
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Disk, 2.0};
  b.raySpacingMm = 1.0;
  const glm::dvec3 dir = glm::normalize(glm::dvec3(0, 1, 1));
  const auto rays = castRays(b, poseAt({0, 0, 0}, dir), 1.0);
  // A 5×5 grid at pitch 1 clipped to radius 2: 13 points ((±2,±1), (±1,±2), corners out).
  EXPECT_EQ(rays.size(), 13u);
  for (const Ray& r : rays) {
    EXPECT_NEAR(glm::dot(r.originMm, dir), 0.0, 1e-12);  // aperture plane through the tip
    EXPECT_LE(glm::length(r.originMm), 2.0 + 1e-12);
    EXPECT_NEAR(glm::length(r.direction - dir), 0.0, 1e-12);
  }
}

TEST(Beam, FocusedRaysMeetAtTheFocus) {
  BeamSpec b;
  b.shape = FocusedBeam{20.0, 50.0};
  b.raySpacingMm = 2.0;
  const glm::dvec3 tip(5, -3, 2);
  const glm::dvec3 dir = glm::normalize(glm::dvec3(1, 0, 1));
  const glm::dvec3 focus = tip + 50.0 * dir;
  for (const Ray& r : castRays(b, poseAt(tip, dir), 1.0)) {
    const glm::dvec3 toFocus = focus - r.originMm;
    const glm::dvec3 off = toFocus - glm::dot(toFocus, r.direction) * r.direction;
    EXPECT_NEAR(glm::length(off), 0.0, 1e-9);
  }
}

TEST(Beam, ConeRimRaysMakeTheHalfAngle) {
  BeamSpec b;
  b.shape = ConeBeam{4.0, 25.0};
  b.raySpacingMm = 1.0;
  const glm::dvec3 dir(0, 0, 1);
  double maxAngle = 0.0;
  for (const Ray& r : castRays(b, poseAt({0, 0, 0}, dir), 1.0))
    maxAngle = std::max(maxAngle, std::acos(glm::dot(r.direction, dir)));
  EXPECT_NEAR(maxAngle * 180.0 / M_PI, 25.0, 1e-9);  // (±4, 0) lies on the rim
  BeamSpec point;
  point.shape = ConeBeam{0.0, 25.0};
  point.rays = 500;
  for (const Ray& r : castRays(point, poseAt({0, 0, 0}, dir), 1.0)) {
    EXPECT_LE(std::acos(std::min(1.0, glm::dot(r.direction, dir))), 25.0 * M_PI / 180.0 + 1e-12);
    EXPECT_EQ(r.originMm, glm::dvec3(0.0));
  }
}

TEST(Beam, NeedleRaysLeaveTheActiveTipInAllDirections) {
  BeamSpec b;
  b.shape = NeedleBeam{15.0};
  b.rays = 1000;
  const glm::dvec3 tip(10, 10, 10);
  const glm::dvec3 dir(0, 0, -1);
  const auto rays = castRays(b, poseAt(tip, dir), 1.0);
  ASSERT_EQ(rays.size(), 1000u);
  glm::dvec3 meanDir(0.0);
  for (const Ray& r : rays) {
    const glm::dvec3 rel = r.originMm - tip;
    EXPECT_NEAR(glm::length(glm::cross(rel, dir)), 0.0, 1e-9);  // on the shaft axis
    const double back = -glm::dot(rel, dir);
    EXPECT_GE(back, -1e-12);
    EXPECT_LE(back, 15.0 + 1e-12);
    meanDir += r.direction;
  }
  // Well spread: the directions nearly cancel out.
  EXPECT_LT(glm::length(meanDir) / 1000.0, 0.01);
}

TEST(Beam, GaussianProfileWeightsByRadius) {
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Square, 3.0};
  b.raySpacingMm = 1.0;
  b.profile = Profile::Gaussian;
  b.sigmaMm = 1.5;
  const auto rays = castRays(b, poseAt({0, 0, 0}, {0, 0, 1}), 1.0);
  const Ray* centre = nullptr;
  const Ray* edge = nullptr;
  for (const Ray& r : rays) {
    if (glm::length(r.originMm) < 1e-12) centre = &r;
    if (std::abs(r.originMm.x - 3.0) < 1e-12 && std::abs(r.originMm.y) < 1e-12) edge = &r;
  }
  ASSERT_NE(centre, nullptr);
  ASSERT_NE(edge, nullptr);
  EXPECT_NEAR(edge->energyJ / centre->energyJ, std::exp(-9.0 / (2 * 1.5 * 1.5)), 1e-12);
}

TEST(Beam, BadParametersAreRejectedByName) {
  auto expectWhere = [](const BeamSpec& b, double energy, const std::string& field) {
    try {
      (void)castRays(b, poseAt({0, 0, 0}, {0, 0, 1}), energy);
      ADD_FAILURE() << "accepted bad " << field;
    } catch (const InputError& e) {
      EXPECT_NE(e.where().find(field), std::string::npos) << e.what();
    }
  };
  BeamSpec needle;
  needle.shape = NeedleBeam{10.0};
  needle.rays = 0;
  expectWhere(needle, 1.0, "rays");
  BeamSpec p;
  p.shape = ParallelBeam{ApertureShape::Disk, 2.0};
  expectWhere(p, NAN, "energyJ");
  expectWhere(p, -1.0, "energyJ");
  p.raySpacingMm = 0.0;
  expectWhere(p, 1.0, "raySpacingMm");
  p.raySpacingMm = 1.0;
  p.profile = Profile::Gaussian;
  expectWhere(p, 1.0, "sigmaMm");
  BeamSpec c;
  c.shape = ConeBeam{1.0, 95.0};
  expectWhere(c, 1.0, "halfAngleDeg");
  BeamSpec f;
  f.shape = FocusedBeam{10.0, -5.0};
  expectWhere(f, 1.0, "focusDepthMm");
  EXPECT_THROW((void)orientationFromDirection({0, 0, 0}), std::invalid_argument);
}
