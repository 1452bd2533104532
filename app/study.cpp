#include "study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <ostream>
#include <sstream>
#include <thread>

#include <glm/glm.hpp>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "plot_loglog.hpp"
#include "scenario.hpp"
#include "session.hpp"

namespace ablate::study {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Number formatting with literal formats (checked by -Wformat): %e, %g and %f at `digits`.
std::string sci(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*e", digits, v);
  return buf;
}
std::string gen(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}
std::string fix(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

SplatKernel gaussianKernel(double sigmaVoxels, int radiusVoxels) {
  SplatKernel k;
  k.type = SplatKernelType::Gaussian;
  k.sigmaVoxels = sigmaVoxels;
  k.radiusVoxels = radiusVoxels;
  return k;
}

Family family(std::string name, double rayFactor, double stepFactor, SplatKernel kernel = {},
              EnergyPrecision precision = EnergyPrecision::Double, int threads = 1) {
  Family f;
  f.name = std::move(name);
  f.knobs.raySpacingFactor = rayFactor;
  f.knobs.stepFactor = stepFactor;
  f.knobs.kernel = kernel;
  f.knobs.precision = precision;
  f.knobs.threads = threads;
  return f;
}

// Names of the families every case shares (the convergence family first).
const char* const kConvergence = "trilinear, rays h/2, step h/2, double";
const char* const kTwoThreads = "trilinear, rays h/2, step h/2, double, 2 threads";

std::vector<Family> families(bool quick) {
  std::vector<Family> v;
  v.push_back(family(kConvergence, 0.5, 0.5));
  v.back().convergence = true;
  v.push_back(family("trilinear, rays h/2, step h/2, float", 0.5, 0.5, {}, EnergyPrecision::Float));
  v.push_back(family(kTwoThreads, 0.5, 0.5, {}, EnergyPrecision::Double, 2));
  v.push_back(family("trilinear, rays h, step h, double", 1.0, 1.0));
  v.push_back(family("trilinear, rays 0.7h, step h/2, double", 0.7, 0.5));
  v.push_back(family("trilinear, rays 0.35h, step h/2, double", 0.35, 0.5));
  v.push_back(
      family("gauss s0.6 r1, rays h/2, step h/2, double", 0.5, 0.5, gaussianKernel(0.6, 1)));
  v.push_back(
      family("gauss s1.0 r2, rays h/2, step h/2, double", 0.5, 0.5, gaussianKernel(1.0, 2)));
  if (!quick) {
    v.push_back(family("trilinear, rays 0.7h^2/mm, step h/2, double", 0.7, 0.5));
    v.back().raySpacingQuadratic = true;
    v.push_back(family("trilinear, rays h/4, step h/4, double", 0.25, 0.25));
    v.push_back(family("trilinear, rays h/2, step h, float", 0.5, 1.0, {}, EnergyPrecision::Float));
  }
  return v;
}

glm::vec3 familyColor(std::size_t i) {
  static const glm::vec3 palette[] = {
      {0.12F, 0.47F, 0.71F}, {1.0F, 0.5F, 0.05F},   {0.17F, 0.63F, 0.17F}, {0.84F, 0.15F, 0.16F},
      {0.58F, 0.4F, 0.74F},  {0.55F, 0.34F, 0.29F}, {0.89F, 0.47F, 0.76F}, {0.5F, 0.5F, 0.5F},
      {0.74F, 0.74F, 0.13F}, {0.09F, 0.75F, 0.81F}, {0.0F, 0.0F, 0.5F},    {0.3F, 0.3F, 0.0F}};
  return palette[i % (sizeof palette / sizeof palette[0])];
}

enum class ExactCase { HalfSpace, GaussNormal, GaussOblique, Chain };

struct CaseInfo {
  const char* name;
  double areaMm2;  // aperture area (rays = area / spacing²)
  double depthMm;  // path length per ray inside the block
  ExactCase id;
  bool usesRays;
};

const CaseInfo kExactCases[] = {
    {"half-space depth", 16.0, 14.0, ExactCase::HalfSpace, true},
    {"Gaussian beam 0 deg", 3.14159 * 81.0, 12.0, ExactCase::GaussNormal, true},
    {"Gaussian beam 30 deg", 3.14159 * 81.0, 14.0, ExactCase::GaussOblique, true},
    {"1-D chain", 0.0, 30.0, ExactCase::Chain, false},
};

double raySpacingOf(const Family& f, double h) {
  return f.raySpacingQuadratic ? f.knobs.raySpacingFactor * h * h : f.knobs.raySpacingFactor * h;
}

// Samples splatted by one run (rays × steps), to keep the study inside its time budget.
double estimatedSamples(const CaseInfo& c, const Family& f, double h) {
  const double steps = c.depthMm / (f.knobs.stepFactor * h);
  if (!c.usesRays) {
    return steps;
  }
  const double s = raySpacingOf(f, h);
  return c.areaMm2 / (s * s) * steps;
}

exact::Outcome runExact(ExactCase c, const exact::Knobs& k) {
  switch (c) {
    case ExactCase::HalfSpace:
      return exact::halfSpaceDepth(k);
    case ExactCase::GaussNormal:
      return exact::gaussianBeamVolume(k, 0.0);
    case ExactCase::GaussOblique:
      return exact::gaussianBeamVolume(k, 30.0);
    case ExactCase::Chain:
      return exact::chainLength(k);
  }
  return {};
}

void say(const StudyOptions& o, const std::string& line) {
  if (o.log) {
    *o.log << line << "\n" << std::flush;
  }
}

std::string rowLine(const Row& r) {
  std::ostringstream os;
  os << "  " << r.caseName << " | " << r.family << " | h " << r.knobs.voxelMm << " mm | error "
     << sci(r.error, 3);
  if (r.dice >= 0.0) {
    os << " | Dice " << fix(r.dice, 4);
  }
  os << " | " << gen(r.secondsPerSimS * 1e3, 3) << " ms per simulated s";
  return os.str();
}

// ---------------------------------------------------------------------------------------------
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

// ---------------------------------------------------------------------------------------------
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

bool StudyResult::allConverged() const {
  return !convergence.empty() && std::all_of(convergence.begin(), convergence.end(),
                                             [](const Convergence& c) { return c.converged; });
}

bool StudyResult::threadIndependent() const {
  return std::all_of(threadChecks.begin(), threadChecks.end(),
                     [](const ThreadCheck& c) { return c.identical; });
}

void markFront(std::vector<Row>& rows) {
  std::map<std::string, std::vector<std::size_t>> byCase;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    byCase[rows[i].caseName].push_back(i);
  }
  for (auto& [name, idx] : byCase) {
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
      if (rows[a].secondsPerSimS != rows[b].secondsPerSimS) {
        return rows[a].secondsPerSimS < rows[b].secondsPerSimS;
      }
      return rows[a].plotError() < rows[b].plotError();
    });
    std::vector<std::size_t> front;
    double best = INFINITY;
    for (std::size_t i : idx) {
      rows[i].pareto = false;
      rows[i].knee = false;
      if (rows[i].plotError() < best) {
        best = rows[i].plotError();
        rows[i].pareto = true;
        front.push_back(i);
      }
    }
    if (front.empty()) {
      continue;
    }
    // Knee: farthest from the chord between the front's ends in (log time, log error).
    auto pt = [&](std::size_t i) {
      return glm::dvec2(std::log10(std::max(rows[i].secondsPerSimS, 1e-12)),
                        std::log10(std::max(rows[i].plotError(), 1e-12)));
    };
    const glm::dvec2 a = pt(front.front()), b = pt(front.back());
    const glm::dvec2 d = b - a;
    const double len = glm::length(d);
    std::size_t knee = front.front();
    double far = -1.0;
    for (std::size_t i : front) {
      const glm::dvec2 p = pt(i) - a;
      const double dist = len > 0.0 ? std::abs(d.x * p.y - d.y * p.x) / len : 0.0;
      if (dist > far) {
        far = dist;
        knee = i;
      }
    }
    rows[knee].knee = true;
  }
}

StudyResult runStudy(const StudyOptions& o) {
  StudyResult res;
  res.quick = o.quick;
  const std::vector<Family> fams = families(o.quick);
  const std::vector<double> hConv =
      o.quick ? std::vector<double>{1.0, 0.5, 0.25} : std::vector<double>{1.0, 0.5, 0.25, 0.125};
  const std::vector<double> hOther =
      o.quick ? std::vector<double>{1.0, 0.5} : std::vector<double>{1.0, 0.5, 0.25};
  const double sampleBudget = o.quick ? 4e6 : 1.2e8;

  for (const CaseInfo& c : kExactCases) {
    say(o, std::string("case: ") + c.name);
    for (const Family& f : fams) {
      if (!c.usesRays && (f.knobs.raySpacingFactor != 0.5 || f.raySpacingQuadratic)) {
        continue;  // one ray
      }
      const bool convLike = f.convergence || f.name == kTwoThreads ||
                            f.knobs.raySpacingFactor == 0.7 || f.knobs.raySpacingFactor == 0.35;
      Convergence conv{c.name, f.name, {}, {}, {}, false};
      for (double h : convLike ? hConv : hOther) {
        if (estimatedSamples(c, f, h) > sampleBudget) {
          continue;
        }
        exact::Knobs k = f.knobs;
        k.voxelMm = h;
        if (f.raySpacingQuadratic) {
          k.raySpacingFactor = f.knobs.raySpacingFactor * h;
        }
        const exact::Outcome out = runExact(c.id, k);
        Row r;
        r.caseName = c.name;
        r.family = f.name;
        r.knobs = k;
        r.raySpacingMm = c.usesRays ? k.raySpacingFactor * h : 0.0;
        r.stepMm = k.stepFactor * h;
        r.value = out.value;
        r.reference = out.exact;
        r.error = out.relativeError();
        r.secondsPerSimS = out.depositS;  // the dose is one step of 1 s
        r.stateHash = out.stateHash;
        say(o, rowLine(r));
        res.rows.push_back(r);
        conv.voxelMm.push_back(h);
        conv.error.push_back(r.error);
      }
      for (std::size_t i = 1; i < conv.error.size(); ++i) {
        conv.order.push_back(std::log(conv.error[i - 1] / conv.error[i]) /
                             std::log(conv.voxelMm[i - 1] / conv.voxelMm[i]));
      }
      conv.converged = conv.error.size() >= 2;
      for (std::size_t i = 1; i < conv.error.size(); ++i) {
        conv.converged = conv.converged && conv.error[i] < conv.error[i - 1];
      }
      if (f.convergence) {
        std::ostringstream os;
        os << "  observed order (" << c.name << ", " << f.name << "):";
        for (double p : conv.order) {
          os << " " << fix(p, 2);
        }
        os << (conv.converged ? "  converges" : "  DOES NOT CONVERGE");
        say(o, os.str());
      }
      res.convergence.push_back(std::move(conv));
    }
    // Thread-count independence: the state hash of the 2-thread runs equals the 1-thread ones.
    ThreadCheck tc{c.name, true};
    for (const Row& a : res.rows) {
      for (const Row& b : res.rows) {
        if (a.caseName == c.name && b.caseName == c.name && a.family == kConvergence &&
            b.family == kTwoThreads && a.knobs.voxelMm == b.knobs.voxelMm) {
          tc.identical = tc.identical && a.stateHash == b.stateHash && a.value == b.value;
        }
      }
    }
    res.threadChecks.push_back(tc);
  }
  // Only the convergence family must converge; the others are shown, not required (the
  // incommensurate 0.7h family is expected to stall: the aliasing bias).
  std::erase_if(res.convergence, [&](const Convergence& c) { return c.family != kConvergence; });

  // CT case.
  {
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
      if (f.raySpacingQuadratic) {
        continue;
      }
      if (o.quick &&
          !(f.convergence || f.name == kTwoThreads || f.knobs.precision == EnergyPrecision::Float ||
            f.knobs.raySpacingFactor == 1.0 || f.knobs.kernel.type == SplatKernelType::Gaussian)) {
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
    ThreadCheck tc{name, true};
    for (const Row& a : res.rows) {
      for (const Row& b : res.rows) {
        if (a.caseName == name && b.caseName == name && a.family == kConvergence &&
            b.family == kTwoThreads && a.knobs.voxelMm == b.knobs.voxelMm) {
          tc.identical = tc.identical && a.stateHash == b.stateHash;
        }
      }
    }
    res.threadChecks.push_back(tc);
  }
  markFront(res.rows);

  // Model only what a scene needs: a small beam in a small and a large volume.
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
  return res;
}

std::string machineDescription() {
  std::string model = "unknown CPU";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto c = line.find(':');
      if (c != std::string::npos) {
        model = line.substr(c + 2);
      }
      break;
    }
  }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads";
}

namespace {

std::string precisionName(EnergyPrecision p) {
  return p == EnergyPrecision::Float ? "float" : "double";
}
std::string kernelName(const SplatKernel& k) {
  if (k.type == SplatKernelType::Trilinear) {
    return "trilinear";
  }
  return "gaussian(sigma=" + gen(k.sigmaVoxels, 2) + ",r=" + std::to_string(k.radiusVoxels) + ")";
}

void writeText(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw InputError(path.string(), "cannot write the file");
    }
    out << text;
    if (!out.flush()) {
      throw InputError(path.string(), "write failed");
    }
  }
  fs::rename(tmp, path);
}

std::string csvOf(const StudyResult& r) {
  std::ostringstream os;
  os << "case,family,kernel,precision,threads,voxelMm,raySpacingMm,stepMm,value,reference,relError,"
        "dice,"
        "secondsPerSimS,pareto,knee\n";
  for (const Row& x : r.rows) {
    os << '"' << x.caseName << "\",\"" << x.family << "\",\"" << kernelName(x.knobs.kernel) << "\","
       << precisionName(x.knobs.precision) << ',' << x.knobs.threads << ','
       << gen(x.knobs.voxelMm, 6) << ',' << gen(x.raySpacingMm, 6) << ',' << gen(x.stepMm, 6) << ','
       << gen(x.value, 10) << ',' << gen(x.reference, 10) << ',' << sci(x.error, 6) << ','
       << (x.dice >= 0.0 ? fix(x.dice, 6) : std::string()) << ',' << sci(x.secondsPerSimS, 6) << ','
       << (x.pareto ? 1 : 0) << ',' << (x.knee ? 1 : 0) << '\n';
  }
  return os.str();
}

std::string markdownOf(const StudyResult& r, const std::string& machine) {
  std::ostringstream os;
  os << "# Speed against error" << (r.quick ? " (quick form)" : "") << "\n\n";
  os << "Produced by `ablate bench" << (r.quick ? " --quick" : "") << "` on " << machine
     << ". Time is wall time of deposition per simulated second (exact cases: the whole dose in "
        "one "
        "step of 1 s); error is relative to the closed form (exact cases) or, for the CT case, the "
        "ablated-volume difference and Dice against the reference run (4x finer rays and steps, "
        "double). h is the voxel size; rays and step are given relative to it.\n\n";
  os << "## Observed convergence order (" << kConvergence << ")\n\n";
  os << "| case | h (mm) | relative error | observed order |\n|---|---|---|---|\n";
  for (const Convergence& c : r.convergence) {
    for (std::size_t i = 0; i < c.error.size(); ++i) {
      os << "| " << c.caseName << " | " << gen(c.voxelMm[i], 4) << " | " << sci(c.error[i], 3)
         << " | " << (i > 0 ? fix(c.order[i - 1], 2) : std::string("")) << " |\n";
    }
  }
  os << "\nAll exact cases converge: " << (r.allConverged() ? "yes" : "NO")
     << ". Results identical for 1 and 2 "
     << "threads: " << (r.threadIndependent() ? "yes" : "NO") << ".\n\n";

  os << "## Ray spacing against voxel size (half-space depth, trilinear, step h/2, double)\n\n";
  os << "| ray spacing | h (mm) | relative error |\n|---|---|---|\n";
  for (const Row& x : r.rows) {
    if (x.caseName == "half-space depth" && x.knobs.kernel.type == SplatKernelType::Trilinear &&
        x.knobs.stepFactor == 0.5 && x.knobs.precision == EnergyPrecision::Double &&
        x.knobs.threads == 1) {
      os << "| " << x.family.substr(11, x.family.find(", step") - 11) << " ("
         << gen(x.raySpacingMm, 4) << " mm) | " << gen(x.knobs.voxelMm, 4) << " | "
         << sci(x.error, 3) << " |\n";
    }
  }

  os << "\n## Pareto front per case (knee marked)\n\n";
  std::vector<std::string> cases;
  for (const Row& x : r.rows) {
    if (std::find(cases.begin(), cases.end(), x.caseName) == cases.end()) {
      cases.push_back(x.caseName);
    }
  }
  for (const std::string& c : cases) {
    os << "### " << c
       << "\n\n| family | h (mm) | rays (mm) | step (mm) | rel. error | Dice | ms per sim. s | "
          "knee |\n"
       << "|---|---|---|---|---|---|---|---|\n";
    std::vector<const Row*> front;
    for (const Row& x : r.rows) {
      if (x.caseName == c && x.pareto) {
        front.push_back(&x);
      }
    }
    std::sort(front.begin(), front.end(),
              [](const Row* a, const Row* b) { return a->secondsPerSimS < b->secondsPerSimS; });
    for (const Row* p : front) {
      const Row& x = *p;
      os << "| " << x.family << " | " << gen(x.knobs.voxelMm, 4) << " | "
         << (x.raySpacingMm > 0.0 ? gen(x.raySpacingMm, 4) : std::string("-")) << " | "
         << gen(x.stepMm, 4) << " | " << sci(x.error, 3) << " | "
         << (x.dice >= 0.0 ? fix(x.dice, 4) : std::string("-")) << " | "
         << gen(x.secondsPerSimS * 1e3, 3) << " | " << (x.knee ? "**knee**" : "") << " |\n";
    }
    os << "\n";
  }
  os << "## Model only what a scene needs (small beam, 1 mm voxels, median time per step)\n\n"
     << "| mu (/mm) | threads | 64^3 (ms) | large | large (ms) | ratio "
        "|\n|---|---|---|---|---|---|\n";
  for (const Scaling& s : r.scaling) {
    os << "| " << gen(s.muPerMm, 3) << " | " << s.threads << " | " << gen(s.smallStepS * 1e3, 3)
       << " | " << s.largeVoxels << "^3 | " << gen(s.largeStepS * 1e3, 3) << " | "
       << fix(s.ratio(), 2) << " |\n";
  }
  os << "\nThe full table (every run) is in speed_vs_error.csv.\n";
  return os.str();
}

}  // namespace

void writeStudy(const StudyResult& r, const fs::path& outDir, const std::string& machine) {
  std::error_code ec;
  fs::create_directories(outDir, ec);
  if (ec) {
    throw InputError(outDir.string(), "cannot create the output folder: " + ec.message());
  }
  writeText(outDir / "speed_vs_error.csv", csvOf(r));
  writeText(outDir / "speed_vs_error.md", markdownOf(r, machine));

  std::vector<std::string> cases;
  std::vector<std::string> famNames;
  for (const Row& x : r.rows) {
    if (std::find(cases.begin(), cases.end(), x.caseName) == cases.end()) {
      cases.push_back(x.caseName);
    }
    if (std::find(famNames.begin(), famNames.end(), x.family) == famNames.end()) {
      famNames.push_back(x.family);
    }
  }
  std::vector<app::LogLogPanel> panels;
  for (const std::string& c : cases) {
    app::LogLogPanel p;
    p.title = c + (c.rfind("CT", 0) == 0 ? " (error: 1 - Dice)" : " (relative error)");
    for (std::size_t fi = 0; fi < famNames.size(); ++fi) {
      app::LogLogCurve curve;
      curve.name = famNames[fi];
      curve.color = familyColor(fi);
      for (const Row& x : r.rows) {
        if (x.caseName == c && x.family == famNames[fi]) {
          curve.points.push_back({x.plotError(), x.secondsPerSimS});
        }
      }
      if (!curve.points.empty()) {
        p.curves.push_back(std::move(curve));
      }
    }
    std::vector<const Row*> front;
    for (const Row& x : r.rows) {
      if (x.caseName == c && x.pareto) {
        front.push_back(&x);
      }
    }
    std::sort(front.begin(), front.end(),
              [](const Row* a, const Row* b) { return a->secondsPerSimS < b->secondsPerSimS; });
    for (const Row* x : front) {
      p.front.push_back({x->plotError(), x->secondsPerSimS});
      if (x->knee) {
        p.knee.push_back({x->plotError(), x->secondsPerSimS});
      }
    }
    panels.push_back(std::move(p));
  }
  app::writeLogLogPlot(outDir / "speed_vs_error.png",
                       std::string("ablate bench") + (r.quick ? " --quick" : "") +
                           ": time per simulated second against error (" + machine + ")",
                       "error", "s per sim. s", panels);
}

}  // namespace ablate::study
