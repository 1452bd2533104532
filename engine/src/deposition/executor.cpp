#include "executor.hpp"

#include <algorithm>
#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include <omp.h>

#include "ablate/error.hpp"

namespace ablate::detail {

namespace {

// Each thread's tasks, in wave order. In a wide graph (many tasks per wave) each thread owns
// blocks of neighbouring rays, b ≡ thread (mod threads), and the blocks rarely wait for each
// other. In a narrow one the longest chain runs through the segments of consecutive rays
// that cross one region (a focus, a needle's tip), and blocks would hand it from core to core
// with its cache lines; there part i of every ray goes to thread i instead, so each part of
// the chain stays on one core and the threads work as a pipeline along the rays.
std::vector<std::vector<std::uint32_t>> ownerLists(const TaskGraph& g, std::size_t nThreads,
                                                   const SchedulerPolicy& p, const Owners& o) {
  std::vector<std::vector<std::uint32_t>> lists(nThreads);
  for (auto& v : lists) {
    v.reserve(g.nTasks / nThreads + 1);
  }
  const auto seg = std::size_t(g.segSteps);
  for (const std::uint32_t t : g.order) {
    const std::uint32_t r = g.taskRay[t];
    std::size_t owner = (r / p.raysPerBlock) % nThreads;
    if (o.alongRays) {
      const std::size_t sg = t - g.taskBase[r];
      const std::size_t live =
          o.lastRaySteps.empty()
              ? g.taskBase[r + 1] - g.taskBase[r]
              : std::max<std::size_t>(1, (std::size_t(o.lastRaySteps[r]) + seg - 1) / seg);
      owner = std::min(nThreads - 1, sg * nThreads / live);
    }
    lists[owner].push_back(t);
  }
  return lists;
}

class Executor {
 public:
  Executor(const TaskGraph& g, std::vector<std::vector<std::uint32_t>> lists,
           const SchedulerPolicy& p, const SegmentRunner& runSegment)
      : g_(g),
        lists_(std::move(lists)),
        p_(p),
        runSegment_(runSegment),
        done_(new std::atomic<bool>[g.nTasks]),
        claimed_(new std::atomic<bool>[g.nTasks]),
        heads_(new std::atomic<std::size_t>[lists_.size()]),
        ran_(lists_.size(), 0) {
    for (std::size_t t = 0; t < g.nTasks; ++t) {
      done_[t].store(false, std::memory_order_relaxed);
      claimed_[t].store(false, std::memory_order_relaxed);
    }
    for (std::size_t i = 0; i < lists_.size(); ++i) {
      heads_[i].store(0, std::memory_order_relaxed);
    }
  }

  // Thread `tid`'s loop: its own ready tasks first, then others', until every list is done.
  void work(std::size_t tid) {
    const std::size_t nThreads = lists_.size();
    const std::vector<std::uint32_t>& mine = lists_[tid];
    std::size_t ran = 0;
    for (int idle = 0;;) {
      // Move this thread's head past its tasks that have run (only the owner moves it).
      std::size_t h = heads_[tid].load(std::memory_order_relaxed);
      while (h < mine.size() && done_[mine[h]].load(std::memory_order_acquire)) {
        ++h;
      }
      heads_[tid].store(h, std::memory_order_relaxed);
      bool any = take(tid, ran);
      for (std::size_t o = 1; !any && o < nThreads; ++o) {
        any = take((tid + o) % nThreads, ran);
      }
      if (any) {
        idle = 0;
        continue;
      }
      bool left = h < mine.size();
      for (std::size_t o = 1; !left && o < nThreads; ++o) {
        const std::size_t w = (tid + o) % nThreads;
        left = heads_[w].load(std::memory_order_relaxed) < lists_[w].size();
      }
      if (!left) {
        break;
      }
      if (++idle > p_.spinsBeforeYield) {
        std::this_thread::yield();
      }
    }
    ran_[tid] = ran;
  }

  // After the team has finished: every task ran exactly once.
  void checkAllRan() const {
    std::size_t ran = 0;
    for (const std::size_t n : ran_) {
      ran += n;
    }
    ABLATE_CHECK_EQ(ran, g_.nTasks);
    for (std::size_t t = 0; t < g_.nTasks; ++t) {
      ABLATE_CHECK(done_[t].load(std::memory_order_relaxed));
    }
  }

 private:
  [[nodiscard]] bool ready(std::uint32_t t) const {
    for (std::size_t q = g_.predStart[t]; q < g_.predStart[t + 1]; ++q) {
      if (!done_[g_.preds[q]].load(std::memory_order_acquire)) {
        return false;
      }
    }
    return true;
  }

  // Runs task t (claimed by this thread), counts it in `ran`, and publishes it as done.
  void run(std::uint32_t t, std::size_t& ran) {
    const std::uint32_t r = g_.taskRay[t];
    runSegment_(r, t - g_.taskBase[r], t + 1 == g_.taskBase[r + 1]);
    ++ran;
    done_[t].store(true, std::memory_order_release);
  }

  // Runs the first ready, unclaimed task in list `w`'s window; false when there is none.
  bool take(std::size_t w, std::size_t& ran) {
    const std::vector<std::uint32_t>& v = lists_[w];
    std::size_t i = heads_[w].load(std::memory_order_relaxed);
    const std::size_t end = std::min(v.size(), i + p_.lookAheadTasks);
    for (; i < end; ++i) {
      const std::uint32_t t = v[i];
      if (!claimed_[t].load(std::memory_order_relaxed) && ready(t) &&
          !claimed_[t].exchange(true, std::memory_order_acq_rel)) {
        run(t, ran);
        return true;
      }
    }
    return false;
  }

  const TaskGraph& g_;
  std::vector<std::vector<std::uint32_t>> lists_;
  const SchedulerPolicy& p_;
  const SegmentRunner& runSegment_;
  std::unique_ptr<std::atomic<bool>[]> done_;
  std::unique_ptr<std::atomic<bool>[]> claimed_;
  std::unique_ptr<std::atomic<std::size_t>[]> heads_;
  std::vector<std::size_t> ran_;  // per thread: the tasks it ran (written as it leaves)
};

}  // namespace

void executeTaskGraph(const TaskGraph& graph, int threads, const SchedulerPolicy& policy,
                      const Owners& owners, const SegmentRunner& runSegment) {
  const auto nThreads = std::size_t(threads);
  auto lists = ownerLists(graph, nThreads, policy, owners);
  std::size_t listed = 0;
  for (const auto& v : lists) {
    listed += v.size();
  }
  ABLATE_CHECK_EQ(listed, graph.nTasks);  // every task has an owner
  Executor ex(graph, std::move(lists), policy, runSegment);
#pragma omp parallel num_threads(threads)
  ex.work(std::size_t(omp_get_thread_num()));
  ex.checkAllRan();
}

}  // namespace ablate::detail
