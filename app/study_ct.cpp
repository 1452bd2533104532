// The study's measurements on real volumes: the CT case (the liver phantom under a HIFU beam
// against a finer reference run) and the cost of a small beam in a small and a large volume.
#include <algorithm>
#include <chrono>
#include <cmath>

#include <glm/glm.hpp>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "scenario.hpp"
#include "session.hpp"
#include "study_internal.hpp"

namespace ablate::study::detail {
using Clock = std::chrono::steady_clock;

namespace {

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The CT case: the liver phantom under a focused (HIFU) beam, first sonication of
// scenarios/hifu-liver.json, at several voxel sizes (nearest-neighbour resampling of the tissue
// classes) against a reference run on the native grid at 4× finer rays and steps in double.

struct CtSetup {
  ClassVolume classes;
  TissueTable table;
  BeamSpec beam;
  ToolState pose;
  double dtS = 0.5;
  double durationS = 10.0;
  double nativeMm = 1.5;
  double defaultRaySpacingMm = 1.0;  // the scenario's
};

CtSetup ctSetup(bool quick) {
  nlohmann::json j = {
      {"version", 1},
      {"name", "bench: HIFU in the liver phantom"},
      {"volume",
       {{"phantom", "liver"}, {"sizeVoxels", quick ? 64 : 96}, {"spacingMm", quick ? 2.25 : 1.5}}},
      {"tissues", {{"preset", "hifu-abdomen"}}},
      {"beam",
       {{"type", "focused"}, {"radiusMm", 30.0}, {"focusDepthMm", 70.0}, {"raySpacingMm", 1.0}}},
      {"device",
       {{"type", "scripted"},
        {"keyframes", nlohmann::json::array({{{"timeS", 0},
                                              {"tipMm", {-18.4, -74.3, 5.8}},
                                              {"direction", {0, 1, 0}},
                                              {"energyOn", true},
                                              {"powerW", 300}}})}}},
      {"simulation", {{"dtS", 0.5}, {"durationS", 10.0}}},
  };
  const app::Scenario s = app::parseScenario(j, "bench:hifu-liver");
  app::Case c = app::loadCase(s);
  CtSetup out;
  out.classes = std::move(c.classes);
  out.table = c.rules.table;
  out.beam = s.beam;
  out.pose.tipMm = {-18.4, -74.3, 5.8};
  out.pose.orientation = orientationFromDirection({0.0, 1.0, 0.0});
  out.pose.energyOn = true;
  out.pose.powerW = 300.0;
  out.dtS = s.dtS;
  out.durationS = 10.0;  // the first sonication
  out.nativeMm = out.classes.grid().spacingMm.x;
  return out;
}

// The same physical extent at voxel size h (axis-aligned grids: faces kept, centres moved).
Grid resampledGrid(const Grid& g, double h) {
  Grid r = g;
  for (int a = 0; a < 3; ++a) {
    const double extent = double(g.size[a]) * g.spacingMm[a];
    r.size[a] = std::max(1, int(std::lround(extent / h)));
    r.spacingMm[a] = extent / double(r.size[a]);
  }
  const glm::dvec3 shift = 0.5 * (r.spacingMm - g.spacingMm);
  r.originMm = g.originMm + g.direction * shift;
  return r;
}

struct CtRun {
  LabelVolume ablated;  // 1 where ablated, on the run's grid
  double ablatedMl = 0.0;
  double secondsPerSimS = 0.0;
  std::uint64_t hash = 0;
};

CtRun runCt(const CtSetup& setup, double voxelMm, double raySpacingMm, double stepMm,
            const SplatKernel& kernel, EnergyPrecision precision, int threads) {
  const Grid g = resampledGrid(setup.classes.grid(), voxelMm);
  ClassVolume cls = std::abs(voxelMm - setup.nativeMm) < 1e-9
                        ? setup.classes
                        : io::resampleNearest(setup.classes, g, "ct");
  AblationState st(std::move(cls), setup.table, precision);
  BeamSpec b = setup.beam;
  b.raySpacingMm = raySpacingMm;
  DepositionSettings ds;
  ds.kernel = kernel;
  ds.stepMm = stepMm;
  ds.threads = threads;
  const auto rays = castRays(b, setup.pose, setup.pose.powerW * setup.dtS);
  const int steps = int(std::lround(setup.durationS / setup.dtS));
  std::vector<double> t;
  for (int i = 0; i < steps; ++i) {
    const auto t0 = Clock::now();
    st.deposit(rays, ds);
    t.push_back(secondsSince(t0));
  }
  CtRun r;
  // The median step (robust on a busy machine), per simulated second.
  std::nth_element(t.begin(), t.begin() + std::ptrdiff_t(t.size() / 2), t.end());
  r.secondsPerSimS = t[t.size() / 2] / setup.dtS;
  r.ablated = LabelVolume(st.grid(), std::uint8_t{0});
  for (std::size_t v = 0; v < r.ablated.size(); ++v) {
    r.ablated[v] = st.ablated(v) ? 1 : 0;
  }
  r.ablatedMl = double(st.ablatedCount()) * st.grid().voxelVolumeMl();
  r.hash = st.stateHash();
  return r;
}

double dice(const LabelVolume& a, const LabelVolume& ref) {
  const LabelVolume on = a.grid() == ref.grid() ? a : io::resampleNearest(a, ref.grid(), "ct");
  std::size_t both = 0, na = 0, nb = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    na += on[i];
    nb += ref[i];
    both += (on[i] & ref[i]);
  }
  return na + nb == 0 ? 1.0 : 2.0 * double(both) / double(na + nb);
}

// A fixed small beam (parallel, 2 mm radius, 0.5 mm rays) entering the top face of an n³ block
// of 1 mm voxels; the median wall time of one step.
double smallBeamStepS(int n, double muPerMm, int threads, int steps) {
  AblationState st = exact::homogeneousBlock({n, n, n}, 1.0, muPerMm, 1e6, EnergyPrecision::Float);
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Disk, 2.0};
  b.raySpacingMm = 0.5;
  const double c = 0.5 * double(n - 1);
  const auto rays = castRays(b, exact::poseAt({c + 0.2, c + 0.3, -1.0}, {0, 0, 1}), 10.0);
  DepositionSettings ds;
  ds.threads = threads;
  std::vector<double> t;
  for (int i = 0; i < steps; ++i) {
    const auto t0 = Clock::now();
    st.deposit(rays, ds);
    t.push_back(secondsSince(t0));
  }
  std::nth_element(t.begin(), t.begin() + std::ptrdiff_t(t.size() / 2), t.end());
  return t[t.size() / 2];
}

}  // namespace

void runCtCase(const StudyOptions& o, const std::vector<Family>& fams, StudyResult& res) {
  const char* name = "CT liver phantom (HIFU)";
  say(o, std::string("case: ") + name);
  const CtSetup setup = ctSetup(o.quick);
  const double h0 = setup.nativeMm;
  const double refRays = setup.defaultRaySpacingMm / 4.0;
  const CtRun ref = runCt(setup, h0, refRays, h0 / 4.0, {}, EnergyPrecision::Double, 1);
  say(o, "  reference: h " + gen(h0, 3) + " mm, rays " + gen(refRays, 3) + " mm, step " +
             gen(h0 / 4.0, 3) + " mm, double: ablated " + fix(ref.ablatedMl, 3) + " mL, " +
             gen(ref.secondsPerSimS * 1e3, 3) + " ms per simulated s");
  if (!(ref.ablatedMl > 0.0)) {
    throw InternalError("bench: the CT reference run ablated nothing");
  }
  const std::vector<double> hs =
      o.quick ? std::vector<double>{h0, 1.5 * h0} : std::vector<double>{h0, 1.5 * h0, 2.0 * h0};
  for (const Family& f : fams) {
    if (f.raySpacingQuadratic() || (o.quick && !inQuickCt(f.variation))) {
      continue;
    }
    for (double h : hs) {
      const double rays = f.knobs.raySpacingFactor * h;
      const double step = f.knobs.stepFactor * h;
      if (rays < refRays - 1e-12 || step < h0 / 4.0 - 1e-12) {
        continue;  // finer than the reference
      }
      const CtRun run =
          runCt(setup, h, rays, step, f.knobs.kernel, f.knobs.precision, f.knobs.threads);
      Row r;
      r.caseName = name;
      r.family = f.name;
      r.variation = f.variation;
      r.knobs = f.knobs;
      r.knobs.voxelMm = h;
      r.raySpacingMm = rays;
      r.stepMm = step;
      r.value = run.ablatedMl;
      r.reference = ref.ablatedMl;
      r.error = std::abs(run.ablatedMl - ref.ablatedMl) / ref.ablatedMl;
      r.dice = dice(run.ablated, ref.ablated);
      r.secondsPerSimS = run.secondsPerSimS;
      r.stateHash = run.hash;
      say(o, rowLine(r));
      res.rows.push_back(r);
    }
  }
  res.threadChecks.push_back(threadCheck(res.rows, name, false));
}

void runScaling(const StudyOptions& o, StudyResult& res) {
  say(o, "scaling: a small beam (2 mm radius) in a small and a large volume");
  const int large = o.quick ? 256 : 512;
  for (double mu : {0.5, 0.01}) {
    for (int threads : {1, 2}) {
      Scaling s;
      s.largeVoxels = large;
      s.threads = threads;
      s.muPerMm = mu;
      const int steps = o.quick ? 15 : 40;
      s.smallStepS = smallBeamStepS(s.smallVoxels, mu, threads, steps);
      s.largeStepS = smallBeamStepS(large, mu, threads, steps);
      say(o, "  mu " + gen(mu, 3) + " /mm, " + std::to_string(threads) +
                 " thread(s): " + std::to_string(s.smallVoxels) + "^3 " +
                 gen(s.smallStepS * 1e3, 3) + " ms, " + std::to_string(large) + "^3 " +
                 gen(s.largeStepS * 1e3, 3) + " ms per step, ratio " + fix(s.ratio(), 2));
      res.scaling.push_back(s);
    }
  }
}

}  // namespace ablate::study::detail
