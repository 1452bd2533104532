// The deposition scheduler's rules, each pinned through SchedulerPolicy: a threshold set so
// that the rule fires, and so that it does not, with what can be seen from outside (did the
// step run threaded, was a graph built or kept) and, always, the bits of one thread: a rule,
// a policy value or a scheduled task that went missing shows as a different state or ledger
// (or as the executor's InternalError when a task did not run).
#include "ablate/deposition_scheduler.hpp"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ablate/deposition.hpp"
#include "ablate/error.hpp"
#include "engine_test_util.hpp"

using namespace ablate;
using ablate::testing::homogeneousState;
using ablate::testing::poseAt;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A cone into tissue that saturates (the order of the updates matters), 40 mm deep.
struct Scene {
  AblationState one = homogeneousState({24, 24, 40}, 1.0, 0.08, 0.5);
  AblationState many = one;
  BeamSpec beam;
  Scene() {
    beam.shape = ConeBeam{4.0, 15.0};
    beam.raySpacingMm = 0.3;
  }
  [[nodiscard]] std::vector<Ray> raysAt(double xMm) const {
    return castRays(beam, poseAt({xMm, 11.5, -2.0}, {0.1, 0.05, 1}), 2.0);
  }
};

struct Outcome {
  bool threaded = false;
  bool built = false;  // a new task graph
};

// One step on `many` with `ds` and on `one` with one thread; their states and ledgers must
// agree bit for bit.
Outcome step(AblationState& one, AblationState& many, const std::vector<Ray>& rays,
             const DepositionSettings& ds, const std::string& what) {
  const std::uint64_t threaded0 = many.scheduler().threadedSteps();
  const std::uint64_t builds0 = many.scheduler().graphBuilds();
  DepositionSettings single = ds;
  single.threads = 1;
  const Ledger l1 = one.deposit(rays, single);
  const Ledger ln = many.deposit(rays, ds);
  EXPECT_EQ(many.stateHash(), one.stateHash()) << what;
  EXPECT_EQ(ln.absorbedJ, l1.absorbedJ) << what;
  EXPECT_EQ(ln.escapedJ, l1.escapedJ) << what;
  EXPECT_EQ(ln.cutoffJ, l1.cutoffJ) << what;
  EXPECT_EQ(ln.raySteps, l1.raySteps) << what;
  EXPECT_EQ(one.scheduler().threadedSteps(), 0U) << what;
  return {many.scheduler().threadedSteps() > threaded0, many.scheduler().graphBuilds() > builds0};
}

// Threads with every graph worth running: rules switched off unless a test sets them.
DepositionSettings threadedSettings(int threads) {
  DepositionSettings ds;
  ds.threads = threads;
  ds.scheduling.minTasksPerWave = 0.0;
  ds.scheduling.rebuildMinTasksPerWave = 0.0;
  ds.scheduling.minLiveStepFraction = 0.0;
  return ds;
}

// The width (tasks per wave) of the scene's graph under `ds`.
double graphWidth(const DepositionSettings& ds) {
  Scene s;
  step(s.one, s.many, s.raysAt(11.5), ds, "width");
  return s.many.scheduler().tasksPerWave();
}

}  // namespace

TEST(Scheduler, FewRaysPerThreadRunOnOneThreadWithoutAGraph) {
  Scene s;
  const auto rays = s.raysAt(11.5);
  ASSERT_GE(rays.size(), 512U);
  DepositionSettings ds = threadedSettings(2);
  ds.scheduling.minRaysPerThread = rays.size() / 2 + 1;  // 2 threads need more rays than there are
  Outcome o = step(s.one, s.many, rays, ds, "above minRaysPerThread");
  EXPECT_FALSE(o.threaded);
  EXPECT_FALSE(o.built);
  ds.scheduling.minRaysPerThread = rays.size() / 2;
  o = step(s.one, s.many, rays, ds, "at minRaysPerThread");
  EXPECT_TRUE(o.threaded);
  EXPECT_TRUE(o.built);
  EXPECT_EQ(s.many.scheduler().graphBuilds(), 1U);
}

TEST(Scheduler, ANarrowGraphRunsOnOneThread) {
  // minTasksPerWave: a graph narrower than it is built but run on one thread.
  const double width = graphWidth(threadedSettings(2));
  ASSERT_GT(width, 1.0);
  for (const double factor : {1.01, 0.99}) {
    Scene s;
    DepositionSettings ds = threadedSettings(2);
    ds.scheduling.minTasksPerWave = factor * width;
    const Outcome o = step(s.one, s.many, s.raysAt(11.5), ds, "minTasksPerWave");
    EXPECT_TRUE(o.built) << factor;
    EXPECT_EQ(o.threaded, factor < 1.0) << factor;
  }
}

TEST(Scheduler, AMovingToolRebuildsOnlyAfterAWideEnoughGraph) {
  // rebuildMinTasksPerWave: rays that changed since the last step get a new graph only when
  // the last one built was at least that wide; else one thread and no graph, until the rays
  // repeat (the tool held still for a step).
  const double width = graphWidth(threadedSettings(2));
  for (const double factor : {1.01, 0.99}) {
    Scene s;
    DepositionSettings ds = threadedSettings(2);
    const std::string what = "rebuildMin " + std::to_string(factor) + "×width";
    Outcome o = step(s.one, s.many, s.raysAt(11.5), ds, what);  // a first graph (rebuildMin 0)
    ASSERT_TRUE(o.built && o.threaded);
    ds.scheduling.rebuildMinTasksPerWave = factor * width;
    o = step(s.one, s.many, s.raysAt(12.0), ds, what + ", moved");
    EXPECT_EQ(o.built, factor < 1.0) << what;
    EXPECT_EQ(o.threaded, factor < 1.0) << what;
    o = step(s.one, s.many, s.raysAt(12.0), ds, what + ", held still");
    EXPECT_EQ(o.built, factor > 1.0) << what;  // built now if it was not before; else kept
    EXPECT_TRUE(o.threaded) << what;
  }
  Scene s;  // no graph yet counts as narrow: infinity never builds for a moving tool
  DepositionSettings ds = threadedSettings(2);
  ds.scheduling.rebuildMinTasksPerWave = kInf;
  for (const double x : {11.5, 12.0, 12.5}) {
    const Outcome o = step(s.one, s.many, s.raysAt(x), ds, "rebuildMin inf, moving");
    EXPECT_FALSE(o.built || o.threaded) << x;
  }
  EXPECT_EQ(s.many.scheduler().tasksPerWave(), 0.0);
}

TEST(Scheduler, RaysThatDiedEarlyLastTimeRunOnOneThread) {
  // minLiveStepFraction: the cone into tissue absorbing 1/mm is cut off after about a fifth
  // of the 64 mm its graph covers.
  for (const double minLive : {0.5, 0.05}) {
    AblationState one = homogeneousState({24, 24, 64}, 1.0, 1.0, 1e6);
    AblationState many = one;
    Scene s;
    const auto rays = s.raysAt(11.5);
    DepositionSettings ds = threadedSettings(2);
    ds.scheduling.minLiveStepFraction = minLive;
    const std::string what = "minLive " + std::to_string(minLive);
    Outcome o = step(one, many, rays, ds, what);
    EXPECT_TRUE(o.threaded) << what;  // nothing known of these rays yet
    o = step(one, many, rays, ds, what);
    EXPECT_FALSE(o.built) << what;
    EXPECT_EQ(o.threaded, minLive < 0.1) << what;
  }
}

TEST(Scheduler, AGraphIsKeptWhileItsRaysAndPolicyStay) {
  // The graph depends on the rays' geometry and on segmentSteps, minTasksPerWave and
  // footprintStrideVoxels: a power change keeps it, any of those changes rebuilds it.
  Scene s;
  DepositionSettings ds = threadedSettings(2);
  auto rays = s.raysAt(11.5);
  EXPECT_TRUE(step(s.one, s.many, rays, ds, "first").built);
  for (Ray& r : rays) {
    r.energyJ *= 3.0;
  }
  EXPECT_FALSE(step(s.one, s.many, rays, ds, "power").built);
  struct Change {
    const char* what;
    void (*apply)(SchedulerPolicy&);
  };
  const std::vector<Change> changes = {
      {"segmentSteps", [](SchedulerPolicy& p) { p.segmentSteps = 7; }},
      {"minTasksPerWave", [](SchedulerPolicy& p) { p.minTasksPerWave = 0.5; }},
      {"footprintStrideVoxels", [](SchedulerPolicy& p) { p.footprintStrideVoxels = 1.5; }},
  };
  for (const Change& c : changes) {
    c.apply(ds.scheduling);
    Outcome o = step(s.one, s.many, rays, ds, c.what);
    EXPECT_TRUE(o.built && o.threaded) << c.what;
    o = step(s.one, s.many, rays, ds, std::string(c.what) + " again");
    EXPECT_FALSE(o.built) << c.what;
    EXPECT_TRUE(o.threaded) << c.what;
  }
}

TEST(Scheduler, EveryOwnerAndWindowGivesTheSequentialBits) {
  // alongRaysBelowTasksPerWave (owners along the rays or ray blocks), raysPerBlock,
  // lookAheadTasks, spinsBeforeYield and footprintRaysPerChunk only decide who runs which
  // task when: every setting runs threaded and gives one thread's bits.
  struct Case {
    const char* what;
    void (*apply)(SchedulerPolicy&);
  };
  const std::vector<Case> cases = {
      {"blocks", [](SchedulerPolicy& p) { p.alongRaysBelowTasksPerWave = 0.0; }},
      {"along the rays", [](SchedulerPolicy& p) { p.alongRaysBelowTasksPerWave = kInf; }},
      {"blocks of one ray",
       [](SchedulerPolicy& p) {
         p.alongRaysBelowTasksPerWave = 0.0;
         p.raysPerBlock = 1;
       }},
      {"window of one", [](SchedulerPolicy& p) { p.lookAheadTasks = 1; }},
      {"yield at once", [](SchedulerPolicy& p) { p.spinsBeforeYield = 0; }},
      {"short segments, fine footprints",
       [](SchedulerPolicy& p) {
         p.segmentSteps = 3;
         p.footprintStrideVoxels = 0.5;
         p.footprintRaysPerChunk = 1;
       }},
  };
  for (const Case& c : cases) {
    for (const int threads : {2, 3, 4}) {
      Scene s;
      DepositionSettings ds = threadedSettings(threads);
      c.apply(ds.scheduling);
      const std::string what = std::string(c.what) + ", " + std::to_string(threads) + " threads";
      for (const double x : {11.5, 11.5, 12.5, 12.5}) {
        EXPECT_TRUE(step(s.one, s.many, s.raysAt(x), ds, what).threaded) << what;
      }
      EXPECT_GT(s.one.ablatedCount(), 0U) << what;  // the caps were reached: order mattered
    }
  }
}

TEST(Scheduler, AStateCanRunOnAnotherScheduler) {
  // deposit(rays, settings, scheduler): the rules and their memory are the given
  // scheduler's; the state's own stays untouched.
  Scene s;
  DepositionScheduler own;
  const DepositionSettings ds = threadedSettings(2);
  for (int i = 0; i < 2; ++i) {
    s.one.deposit(s.raysAt(11.5), DepositionSettings{});
    s.many.deposit(s.raysAt(11.5), ds, own);
    EXPECT_EQ(s.many.stateHash(), s.one.stateHash());
  }
  EXPECT_EQ(own.graphBuilds(), 1U);
  EXPECT_EQ(own.threadedSteps(), 2U);
  EXPECT_EQ(s.many.scheduler().graphBuilds(), 0U);
  EXPECT_EQ(s.many.scheduler().threadedSteps(), 0U);
}

TEST(Scheduler, PolicyValuesOutsideTheirRangeAreRejectedByName) {
  AblationState st = homogeneousState({8, 8, 8}, 1.0, 0.1, 1.0);
  Ray r;
  r.originMm = {4, 4, -1};
  r.direction = {0, 0, 1};
  r.energyJ = 1.0;
  struct Bad {
    const char* field;
    void (*apply)(SchedulerPolicy&);
  };
  const std::vector<Bad> bads = {
      {"segmentSteps", [](SchedulerPolicy& p) { p.segmentSteps = 0; }},
      {"raysPerBlock", [](SchedulerPolicy& p) { p.raysPerBlock = 0; }},
      {"lookAheadTasks", [](SchedulerPolicy& p) { p.lookAheadTasks = 0; }},
      {"spinsBeforeYield", [](SchedulerPolicy& p) { p.spinsBeforeYield = -1; }},
      {"footprintStrideVoxels", [](SchedulerPolicy& p) { p.footprintStrideVoxels = 0.0; }},
      {"footprintStrideVoxels", [](SchedulerPolicy& p) { p.footprintStrideVoxels = kInf; }},
      {"footprintRaysPerChunk", [](SchedulerPolicy& p) { p.footprintRaysPerChunk = 0; }},
  };
  for (const Bad& b : bads) {
    DepositionSettings ds;
    b.apply(ds.scheduling);
    try {
      st.deposit(std::span(&r, 1), ds);
      ADD_FAILURE() << b.field << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where(), std::string("deposition.scheduling.") + b.field) << e.what();
    }
  }
  EXPECT_EQ(st.total().emittedJ, 0.0);
}
