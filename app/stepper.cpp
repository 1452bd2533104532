#include "stepper.hpp"

#include <chrono>
#include <cstdio>

#include "needle_session.hpp"

namespace ablate::app {

ZoneCounter::ZoneCounter(const AblationState& st, const LabelVolume& labels, int tumourLabel)
    : st_(st), labels_(labels), tumour_(tumourLabel), perBrick_(st.brickVersion().size(), {0, 0}) {}

void ZoneCounter::update() {
  const auto& ver = st_.brickVersion();
  const glm::ivec3 nb = st_.brickCounts();
  const glm::ivec3 n = st_.grid().size;
  const int b = 1 << AblationState::kBrickLog2;
  for (std::size_t i = 0; i < ver.size(); ++i) {
    if (ver[i] <= seen_) {
      continue;
    }
    const glm::ivec3 bi(int(i % std::size_t(nb.x)),
                        int((i / std::size_t(nb.x)) % std::size_t(nb.y)),
                        int(i / (std::size_t(nb.x) * std::size_t(nb.y))));
    std::array<std::size_t, 2> cnt{0, 0};
    for (int z = bi.z * b; z < std::min(n.z, (bi.z + 1) * b); ++z) {
      for (int y = bi.y * b; y < std::min(n.y, (bi.y + 1) * b); ++y) {
        for (int x = bi.x * b; x < std::min(n.x, (bi.x + 1) * b); ++x) {
          const std::size_t v = st_.grid().linear(x, y, z);
          if (st_.ablated(v)) {
            ++cnt[tumour_ > 0 && labels_[v] == tumour_ ? 0 : 1];
          }
        }
      }
    }
    total_[0] += cnt[0] - perBrick_[i][0];
    total_[1] += cnt[1] - perBrick_[i][1];
    perBrick_[i] = cnt;
  }
  seen_ = st_.version();
}

namespace {
devices::SafetyConfig safetyConfig(const Scenario& s) {
  devices::SafetyConfig cfg;
  cfg.staleAfterS = s.device.staleAfterS;
  return cfg;
}
}  // namespace

SessionStepper::SessionStepper(const Scenario& s, const Case& c,
                               std::unique_ptr<devices::ToolDevice> device, int threads,
                               std::function<void(const std::string&)> log)
    : s_(s),
      state_(c.classes, c.rules.table, s.precision),
      device_(std::move(device), safetyConfig(s),
              [log = std::move(log)](const devices::SafetyEvent& e) {
                if (!log) {
                  return;
                }
                char buf[32];
                std::snprintf(buf, sizeof buf, "t=%.3f s: ", e.timeS);
                log(buf + e.message);
              }),
      ds_(s.deposition),
      beam_(s.beam),
      dtS_(s.dtS),
      zone_(state_, c.labels, c.tumourLabel),
      needle_(makeNeedleTrack(s, c)) {
  ds_.threads = threads;
  if (s.physics.model == PhysicsModel::Bioheat) {
    thermal_.emplace(s, c, threads);
  }
  // raySpacingMm 0 (the default): half the smallest voxel spacing (docs/speed-vs-error.md).
  if (beam_.raySpacingMm == 0.0) {
    beam_.raySpacingMm = 0.5 * c.ct.grid().minSpacingMm();
  }
  if (c.tumourLabel > 0) {
    for (std::uint8_t l : c.labels.values()) {
      tumourVoxels_ += l == c.tumourLabel ? 1 : 0;
    }
  }
}

void SessionStepper::applyEdit(const devices::TissueEdit& e) {
  if (e.tissueClass < 0 || e.tissueClass > 255) {
    throw InputError("tissueClass", "no tissue class " + std::to_string(e.tissueClass));
  }
  state_.setTissueResponse(std::uint8_t(e.tissueClass), e.attenuationPerMm, e.thresholdJPerMl);
  zone_.update();  // a new threshold changes which voxels count as ablated
  if (editSink_) {
    editSink_(e);
  }
}

void SessionStepper::editTissue(int tissueClass, double attenuationPerMm, double thresholdJPerMl) {
  applyEdit({timeS(), tissueClass, attenuationPerMm, thresholdJPerMl});
}

void SessionStepper::scheduleTissueEdits(std::vector<devices::TissueEdit> edits) {
  scheduled_ = std::move(edits);
  nextScheduled_ = 0;
}

SessionStepper::Step SessionStepper::step() {
  Step out;
  const double t = double(k_) * dtS_;
  while (nextScheduled_ < scheduled_.size() && scheduled_[nextScheduled_].timeS <= t) {
    applyEdit(scheduled_[nextScheduled_++]);
  }
  out.sample = device_.poll(t);
  if (needle_) {
    NeedleUpdate u = atField(s_, "needle", [&] { return needle_->update(out.sample.state); });
    out.sample.state = u.tool;
    out.needleEvents = std::move(u.events);
    out.criticalAhead = std::move(u.ahead);
  }
  out.energyOn = out.sample.state.energyOn && out.sample.state.powerW > 0.0;
  if (thermal_) {
    const auto d0 = std::chrono::steady_clock::now();
    const ThermalCoupling::StepPower p =
        thermal_->step(beam_, out.sample.state, out.energyOn, ds_, dtS_, state_);
    out.requestedPowerW = p.requestedW;
    out.deliveredPowerW = p.deliveredW;
    out.depositMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - d0).count();
  } else if (out.energyOn) {
    out.requestedPowerW = out.sample.state.powerW;
    out.deliveredPowerW = out.sample.state.powerW;
    const auto d0 = std::chrono::steady_clock::now();
    const auto rays = atField(s_, "beam", [&] {
      return castRays(beam_, out.sample.state, out.sample.state.powerW * dtS_);
    });
    state_.deposit(rays, ds_);
    out.depositMs =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - d0).count();
  }
  zone_.update();
  ++k_;
  out.tEndS = double(k_) * dtS_;
  return out;
}

std::uint64_t SessionStepper::stateHash() const {
  if (!thermal_) {
    return state_.stateHash();
  }
  return combinedHash(state_.stateHash(), thermal_->solver().stateHash());
}

double SessionStepper::coverage() const {
  return tumourVoxels_ > 0 ? double(zone_.tumour()) / double(tumourVoxels_) : 0.0;
}

}  // namespace ablate::app
