#include "task_graph.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "ray_steps.hpp"

namespace ablate::detail {

namespace {

constexpr std::uint32_t kNone = ~std::uint32_t{0};

// The bricks each segment of one ray may touch.
struct RayFootprint {
  std::vector<std::uint32_t> bricks;   // segment s's: bricks[offsets[s] .. offsets[s + 1])
  std::vector<std::uint32_t> offsets;  // one more than the ray has segments
  std::uint64_t coveredSteps = 0;      // the steps the ray has inside the grid
};

// `seen[b] == stamp` marks bricks already listed for the segment (a new stamp per segment).
struct BrickSet {
  std::vector<std::uint32_t> seen;
  std::uint32_t stamp = 0;
};

// The bricks [lo, hi] (brick coordinates) not yet listed for the current segment, appended.
void addBricks(const glm::ivec3& lo, const glm::ivec3& hi, const glm::ivec3& bricks, BrickSet& set,
               std::vector<std::uint32_t>& out) {
  for (int z = lo.z; z <= hi.z; ++z) {
    for (int y = lo.y; y <= hi.y; ++y) {
      for (int x = lo.x; x <= hi.x; ++x) {
        const auto b = std::uint32_t(x + bricks.x * (y + bricks.y * z));
        if (set.seen[b] != set.stamp) {
          set.seen[b] = set.stamp;
          out.push_back(b);
        }
      }
    }
  }
}

// Cuts `ray` into segments of segSteps full steps (at least one; the last also carries the
// shorter step and the escape) and lists, per segment, a superset of the bricks its splats
// can touch, whatever the ray's energy does: coarse points at most footprintStrideVoxels
// apart per axis along the segment, each covering the samples within half a coarse step of
// it, dilated by the splat kernel's reach. A superset is all the graph needs: a larger
// footprint only adds waiting, never a wrong order.
void footprint(const Ray& ray, const MarchLayout& layout, std::int64_t segSteps,
               double strideVoxels, BrickSet& set, RayFootprint& fp) {
  fp.bricks.clear();
  fp.offsets.assign(1, 0);
  fp.coveredSteps = 0;
  const Clipped c = ray.energyJ > 0.0 ? clipToGrid(*layout.grid, ray) : Clipped{};
  if (!(ray.energyJ > 0.0) || !c.hit()) {
    fp.offsets.push_back(0);  // one segment that touches nothing
    return;
  }
  const glm::ivec3 n = layout.grid->size;
  const double stepMm = layout.stepMm;
  const Steps steps = stepsOf(c, stepMm);
  const std::int64_t nSeg = std::max<std::int64_t>(1, (steps.full + segSteps - 1) / segSteps);
  const double maxComp = std::max({std::abs(c.dir.x), std::abs(c.dir.y), std::abs(c.dir.z)});
  const double coarseT = strideVoxels / maxComp;
  const double reach = layout.kernel.type == SplatKernelType::Trilinear
                           ? 1.0
                           : double(layout.kernel.radiusVoxels) + 0.5;
  glm::dvec3 half;
  for (int a = 0; a < 3; ++a) {
    half[a] = std::abs(c.dir[a]) * 0.5 * coarseT + reach + 1e-9;
  }
  for (std::int64_t sg = 0; sg < nSeg; ++sg) {
    ++set.stamp;
    const double tA = std::min(c.tEnter + double(sg * segSteps) * stepMm, c.tExit);
    const double tB = sg + 1 == nSeg
                          ? c.tExit
                          : std::min(c.tEnter + double((sg + 1) * segSteps) * stepMm, c.tExit);
    const auto nCoarse = std::int64_t(std::ceil((tB - tA) / coarseT));
    glm::ivec3 lastLo(-1), lastHi(-1);
    for (std::int64_t k = 0; k <= nCoarse; ++k) {
      const glm::dvec3 p = c.p0 + std::min(tA + double(k) * coarseT, tB) * c.dir;
      glm::ivec3 lo, hi;
      for (int a = 0; a < 3; ++a) {
        lo[a] =
            std::clamp(int(std::floor(p[a] - half[a])), 0, n[a] - 1) >> AblationState::kBrickLog2;
        hi[a] = std::clamp(int(std::floor(p[a] + half[a])) + 1, 0, n[a] - 1) >>
                AblationState::kBrickLog2;
      }
      if (lo != lastLo || hi != lastHi) {
        lastLo = lo;
        lastHi = hi;
        addBricks(lo, hi, layout.bricks, set, fp.bricks);
      }
    }
    fp.offsets.push_back(std::uint32_t(fp.bricks.size()));
  }
  fp.coveredSteps = std::uint64_t(steps.full) + (steps.remMm > 0.0 ? 1U : 0U);
}

// The graph's edges in task order, given the footprints; returns each task's wave.
std::vector<std::uint32_t> linkTasks(const std::vector<RayFootprint>& fps, std::size_t nBricks,
                                     TaskGraph& g) {
  const std::size_t nRays = fps.size();
  g.taskBase.assign(nRays + 1, 0);
  for (std::size_t i = 0; i < nRays; ++i) {
    g.taskBase[i + 1] = g.taskBase[i] + (fps[i].offsets.size() - 1);
    g.coveredSteps += fps[i].coveredSteps;
  }
  g.nTasks = g.taskBase[nRays];
  g.taskRay.resize(g.nTasks);
  g.predStart.assign(g.nTasks + 1, 0);
  std::vector<std::uint32_t> lastTask(nBricks, kNone);
  std::vector<std::uint32_t> lastWave(nBricks, 0);
  std::vector<std::uint32_t> wave(g.nTasks, 0);
  std::vector<std::uint32_t> predSeen(g.nTasks, kNone);  // predSeen[p] == t: p listed for t
  for (std::size_t i = 0; i < nRays; ++i) {
    const RayFootprint& fp = fps[i];
    for (std::size_t sg = 0; sg + 1 < fp.offsets.size(); ++sg) {
      const auto t = std::uint32_t(g.taskBase[i] + sg);
      g.taskRay[t] = std::uint32_t(i);
      std::uint32_t w = 0;
      if (sg > 0) {
        w = wave[t - 1];
        predSeen[t - 1] = t;
        g.preds.push_back(t - 1);
      }
      const auto bricksOf =
          std::span(fp.bricks).subspan(fp.offsets[sg], fp.offsets[sg + 1] - fp.offsets[sg]);
      for (std::uint32_t b : bricksOf) {
        w = std::max(w, lastWave[b]);
        const std::uint32_t p = lastTask[b];
        if (p != kNone && predSeen[p] != t) {
          predSeen[p] = t;
          g.preds.push_back(p);
        }
      }
      g.predStart[t + 1] = g.preds.size();
      ++w;
      for (std::uint32_t b : bricksOf) {
        lastWave[b] = w;
        lastTask[b] = t;
      }
      wave[t] = w;
    }
  }
  return wave;
}

// The tasks sorted by wave (stable: task order within a wave).
void orderByWave(const std::vector<std::uint32_t>& wave, std::uint32_t nWaves, TaskGraph& g) {
  std::vector<std::size_t> start(std::size_t(nWaves) + 2, 0);
  for (std::size_t t = 0; t < g.nTasks; ++t) {
    ++start[wave[t] + 1];
  }
  for (std::size_t w = 1; w < start.size(); ++w) {
    start[w] += start[w - 1];
  }
  g.order.resize(g.nTasks);
  for (std::size_t t = 0; t < g.nTasks; ++t) {
    g.order[start[wave[t]]++] = std::uint32_t(t);
  }
}

}  // namespace

bool sameGeometry(const Ray& a, const Ray& b) {
  return a.originMm == b.originMm && a.direction == b.direction &&
         (a.energyJ > 0.0) == (b.energyJ > 0.0);
}

bool TaskGraph::fits(std::span<const Ray> r, const MarchLayout& layout,
                     const SchedulerPolicy& p) const {
  const SplatKernel& k = layout.kernel;
  if (r.size() != rays.size() || layout.stepMm != stepMm || p.segmentSteps != segSteps ||
      p.minTasksPerWave != minTasksPerWave || p.footprintStrideVoxels != footprintStrideVoxels ||
      k.type != kernel.type ||
      (k.type == SplatKernelType::Gaussian && k.radiusVoxels != kernel.radiusVoxels)) {
    return false;
  }
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (!sameGeometry(r[i], rays[i])) {
      return false;
    }
  }
  return true;
}

std::uint64_t geometryKey(std::span<const Ray> rays, const MarchLayout& layout,
                          const SchedulerPolicy& p) {
  std::uint64_t h = 0x9E3779B97F4A7C15ULL;
  auto eat = [&h](double v) {
    std::uint64_t x = 0;
    std::memcpy(&x, &v, sizeof x);
    h ^= x + 0x9E3779B97F4A7C15ULL + (h << 6) + (h >> 2);
    h *= 0xFF51AFD7ED558CCDULL;
    h ^= h >> 32;
  };
  for (const Ray& r : rays) {
    for (int a = 0; a < 3; ++a) {
      eat(r.originMm[a]);
      eat(r.direction[a]);
    }
    eat(r.energyJ > 0.0 ? 1.0 : 0.0);
  }
  const SplatKernel& k = layout.kernel;
  eat(layout.stepMm);
  eat(double(p.segmentSteps));
  eat(p.minTasksPerWave);
  eat(p.footprintStrideVoxels);
  eat(double(int(k.type)));
  eat(k.type == SplatKernelType::Gaussian ? double(k.radiusVoxels) : 0.0);
  return h;
}

TaskGraph buildTaskGraph(std::span<const Ray> rays, const MarchLayout& layout,
                         const SchedulerPolicy& p, int threads) {
  const std::size_t nRays = rays.size();
  const std::size_t nBricks =
      std::size_t(layout.bricks.x) * std::size_t(layout.bricks.y) * std::size_t(layout.bricks.z);
  TaskGraph g;
  g.rays.assign(rays.begin(), rays.end());
  g.stepMm = layout.stepMm;
  g.kernel = layout.kernel;
  g.segSteps = p.segmentSteps;
  g.minTasksPerWave = p.minTasksPerWave;
  g.footprintStrideVoxels = p.footprintStrideVoxels;
  std::vector<RayFootprint> fps(nRays);
#pragma omp parallel num_threads(threads)
  {
    BrickSet set{std::vector<std::uint32_t>(nBricks, kNone), 0};
#pragma omp for schedule(dynamic, p.footprintRaysPerChunk)
    for (std::size_t i = 0; i < nRays; ++i) {
      footprint(rays[i], layout, g.segSteps, p.footprintStrideVoxels, set, fps[i]);
    }
  }
  const std::vector<std::uint32_t> wave = linkTasks(fps, nBricks, g);
  const std::uint32_t nWaves = wave.empty() ? 0 : *std::max_element(wave.begin(), wave.end());
  // A wave is one link of the longest chain of tasks, so tasks per wave bounds the speed-up.
  g.tasksPerWave = nWaves > 0 ? double(g.nTasks) / double(nWaves) : 0.0;
  g.serial =
      double(nWaves) * p.minTasksPerWave > double(g.nTasks) || std::size_t(nWaves) == g.nTasks;
  if (!g.serial) {
    orderByWave(wave, nWaves, g);
  }
  return g;
}

}  // namespace ablate::detail
