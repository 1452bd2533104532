#include "ablate/needle.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "ablate/error.hpp"
#include "ablate/ray_box.hpp"

namespace ablate {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

std::string at(const std::string& file, const std::string& path) {
  return file.empty() ? path : file + ": " + path;
}

void requireFinite(double v, bool ok, const std::string& where, const char* rule) {
  if (!std::isfinite(v) || !ok) {
    throw InputError(where, std::string("must be ") + rule + ", got " + std::to_string(v));
  }
}

// Calls f(linearIndex, t0, t1) for every voxel the segment a -> b crosses, in order from a, with
// t the fraction of the segment (0 at a, 1 at b) and t1 > t0; stops when f returns false. The
// voxels are the grid's boxes [i - 1/2, i + 1/2] in index space (Amanatides–Woo traversal);
// index space is an affine image of world space, so fractions of t are fractions of length.
template <class F>
void walkVoxels(const Grid& g, const glm::dvec3& aMm, const glm::dvec3& bMm, F&& f) {
  const glm::dvec3 p = g.worldToIndex(aMm);
  const glm::dvec3 d = g.worldToIndex(bMm) - p;
  const auto clip = clipRayToBox(p, d, glm::dvec3(-0.5), glm::dvec3(g.size) - 0.5,
                                 NeedlePolicy::kParallelEps);
  if (!clip || clip->tEnterMm >= 1.0) {
    return;
  }
  const double tEnd = std::min(clip->tExitMm, 1.0);
  double t = clip->tEnterMm;
  const glm::dvec3 p0 = p + t * d;
  glm::ivec3 v(0);
  glm::ivec3 step(0);
  glm::dvec3 tMax(std::numeric_limits<double>::infinity());
  glm::dvec3 tDelta(std::numeric_limits<double>::infinity());
  for (int a = 0; a < 3; ++a) {
    v[a] = std::clamp(int(std::floor(p0[a] + 0.5)), 0, g.size[a] - 1);
    if (d[a] > NeedlePolicy::kParallelEps) {
      step[a] = 1;
      tMax[a] = (double(v[a]) + 0.5 - p[a]) / d[a];
      tDelta[a] = 1.0 / d[a];
    } else if (d[a] < -NeedlePolicy::kParallelEps) {
      step[a] = -1;
      tMax[a] = (double(v[a]) - 0.5 - p[a]) / d[a];
      tDelta[a] = -1.0 / d[a];
    }
  }
  while (t < tEnd) {
    const int axis = (tMax.x <= tMax.y && tMax.x <= tMax.z) ? 0 : (tMax.y <= tMax.z ? 1 : 2);
    const double tNext = std::min(tMax[axis], tEnd);
    if (tNext > t) {
      if (!f(g.linear(v.x, v.y, v.z), t, tNext)) {
        return;
      }
      t = tNext;
    }
    if (tMax[axis] >= tEnd) {
      return;
    }
    v[axis] += step[axis];
    if (v[axis] < 0 || v[axis] >= g.size[axis]) {
      return;
    }
    tMax[axis] += tDelta[axis];
  }
}

// Per-label length of one shaft pose and where each label first appears along it.
struct ShaftLengths {
  std::array<double, 256> lengthMm{};
  std::array<double, 256> firstMm{};  // distance from the entry to the label's first voxel
};

ShaftLengths measureShaft(const LabelVolume& labels, const glm::dvec3& entryMm,
                          const glm::dvec3& tipMm) {
  ShaftLengths s;
  s.firstMm.fill(std::numeric_limits<double>::infinity());
  const double lengthMm = glm::length(tipMm - entryMm);
  walkVoxels(labels.grid(), entryMm, tipMm, [&](std::size_t i, double t0, double t1) {
    const std::uint8_t v = labels[i];
    s.lengthMm[v] += (t1 - t0) * lengthMm;
    s.firstMm[v] = std::min(s.firstMm[v], t0 * lengthMm);
    return true;
  });
  return s;
}

glm::dvec3 anyPerpendicular(const glm::dvec3& u) {
  const glm::dvec3 other = std::abs(u.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0)
                                               : glm::dvec3(0.0, 1.0, 0.0);
  return glm::normalize(glm::cross(u, other));
}

// The unit vector at angle maxRad from `axis`, in the plane of axis and d, on d's side.
glm::dvec3 clampToCone(const glm::dvec3& axis, const glm::dvec3& d, double maxRad) {
  glm::dvec3 perp = d - glm::dot(d, axis) * axis;
  const double len = glm::length(perp);
  perp = len > NeedlePolicy::kParallelEps ? perp / len : anyPerpendicular(axis);
  return std::cos(maxRad) * axis + std::sin(maxRad) * perp;
}

// The shortest rotation taking unit a onto unit b.
glm::dquat rotationBetween(const glm::dvec3& a, const glm::dvec3& b) {
  const double c = std::clamp(glm::dot(a, b), -1.0, 1.0);
  if (c > 1.0 - NeedlePolicy::kParallelEps) {
    return {1.0, 0.0, 0.0, 0.0};
  }
  const glm::dvec3 axis =
      c < -1.0 + NeedlePolicy::kParallelEps ? anyPerpendicular(a) : glm::normalize(glm::cross(a, b));
  return glm::angleAxis(std::acos(c), axis);
}

double angleDeg(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0)) / kDegToRad;
}

glm::dvec3 pointingOf(const ToolState& s) {
  const glm::dvec3 d = s.direction();
  const double len = glm::length(d);
  if (!(len > 0.0) || !std::isfinite(len)) {
    throw InputError("tool.orientation", "the pose has no usable pointing direction");
  }
  return d / len;
}

}  // namespace

void NeedleSettings::validate(const std::string& where) const {
  const std::string w = where + ".";
  requireFinite(lateralToleranceMm, lateralToleranceMm > 0.0, w + "lateralToleranceMm", "> 0 mm");
  requireFinite(maxPivotDeg, maxPivotDeg >= 0.0 && maxPivotDeg <= 90.0, w + "maxPivotDeg",
                "in [0, 90] degrees");
  if (skinHu.has_value() == !skinLabel.empty()) {
    throw InputError(w + (skinHu ? "skinLabel" : "skinHu"),
                     "give exactly one of skinHu and skinLabel");
  }
  if (skinHu) {
    requireFinite(*skinHu, true, w + "skinHu", "a finite HU value");
  }
  requireFinite(lookAheadMm, lookAheadMm >= 0.0, w + "lookAheadMm", ">= 0 mm");
  requireFinite(ctdiVolMGy, ctdiVolMGy >= 0.0, w + "ctdiVolMGy", ">= 0 mGy");
  if (scanSlices < 1) {
    throw InputError(w + "scanSlices", "must be >= 1, got " + std::to_string(scanSlices));
  }
  requireFinite(scanSliceThicknessMm, scanSliceThicknessMm > 0.0, w + "scanSliceThicknessMm",
                "> 0 mm");
}

NeedleTrack::NeedleTrack(const HuVolume& ct, const LabelVolume* labels,
                         const std::map<std::string, int>& labelValues,
                         const std::vector<std::string>& critical, const NeedleSettings& settings,
                         const std::string& file)
    : ct_(&ct), labels_(labels), settings_(settings) {
  settings_.validate(at(file, "needle"));
  if (labels_ != nullptr && !(labels_->grid() == ct_->grid())) {
    throw InputError(at(file, "labels"), "the labels' grid differs from the CT's");
  }
  for (const auto& [name, value] : labelValues) {
    if (value < 1 || value > 255) {
      throw InputError(at(file, "labels." + name),
                       "label values must be 1..255, got " + std::to_string(value));
    }
    if (labelName_[std::size_t(value)].empty()) {
      labelName_[std::size_t(value)] = name;
    }
  }
  const auto valueOf = [&](const std::string& name, const std::string& where) {
    const auto it = labelValues.find(name);
    if (labels_ == nullptr || it == labelValues.end()) {
      throw InputError(at(file, where), "no label named \"" + name + "\"");
    }
    return it->second;
  };
  if (!settings_.skinLabel.empty()) {
    skinValue_ = valueOf(settings_.skinLabel, "needle.skinLabel");
  }
  for (std::size_t i = 0; i < critical.size(); ++i) {
    critical_[std::size_t(valueOf(critical[i], "score.critical[" + std::to_string(i) + "]"))] =
        true;
  }
}

bool NeedleTrack::insideBody(const glm::dvec3& pointMm) const {
  const Grid& g = ct_->grid();
  const glm::dvec3 idx = g.worldToIndex(pointMm);
  for (int a = 0; a < 3; ++a) {
    if (!(idx[a] >= -0.5 && idx[a] < double(g.size[a]) - 0.5)) {
      return false;  // outside the grid (or not finite): not body
    }
  }
  const glm::ivec3 v(glm::floor(idx + 0.5));
  const std::size_t i = g.linear(v.x, v.y, v.z);
  return skinValue_ >= 0 ? (*labels_)[i] == skinValue_ : double((*ct_)[i]) > *settings_.skinHu;
}

std::optional<glm::dvec3> NeedleTrack::findEntry(const glm::dvec3& tipMm,
                                                 const glm::dvec3& direction) const {
  if (!insideBody(tipMm)) {
    return std::nullopt;
  }
  // Back along the shaft from the tip: the entry is where the run of body voxels holding the
  // tip ends, i.e. the face through which the shaft enters the first body voxel of that run.
  const Grid& g = ct_->grid();
  const auto bounds = g.worldBounds();
  const double reachMm = glm::length(bounds[1] - bounds[0]) + 1.0;
  double tBody = 0.0;
  walkVoxels(g, tipMm, tipMm - reachMm * direction, [&](std::size_t i, double /*t0*/, double t1) {
    const bool body = skinValue_ >= 0 ? (*labels_)[i] == skinValue_
                                      : double((*ct_)[i]) > *settings_.skinHu;
    if (body) {
      tBody = t1;
    }
    return body;
  });
  if (!(tBody > 0.0)) {
    return std::nullopt;  // the tip sits on the body's surface
  }
  return tipMm - (tBody * reachMm) * direction;
}

void NeedleTrack::startTrack(const glm::dvec3& entryMm, const ToolState& pose,
                             NeedleEventKind why, std::vector<NeedleEvent>& events) {
  pose_.inserted = true;
  pose_.entryMm = entryMm;
  pose_.axis = pointingOf(pose);
  pose_.direction = pose_.axis;
  pose_.tipMm = pose.tipMm;
  pose_.depthMm = glm::length(pose.tipMm - entryMm);
  ++counts_.insertions;
  if (why == NeedleEventKind::Reinsertion) {
    ++counts_.repositionings;
  }
  counts_.entryMm = entryMm;
  trackLengthMm_.fill(0.0);
  trackPunctured_.fill(false);
  trackDepthMaxMm_ = 0.0;
  events.push_back({why, pose.timeS, entryMm, {}, 0.0});
}

void NeedleTrack::endTrack() {
  for (std::size_t v = 0; v < trackLengthMm_.size(); ++v) {
    doneLengthMm_[v] += trackLengthMm_[v];
  }
  trackLengthMm_.fill(0.0);
  pose_.inserted = false;
  pose_.depthMm = 0.0;
}

ToolState NeedleTrack::constrain(const ToolState& requested, std::vector<NeedleEvent>& events) {
  const glm::dvec3 d = pointingOf(requested);
  const glm::dvec3 r = requested.tipMm - pose_.entryMm;
  const double depthMm = glm::dot(r, d);
  const double lateralMm = glm::length(r - depthMm * d);
  if (lateralMm > settings_.lateralToleranceMm || !(depthMm > 0.0)) {
    // Off the track sideways (a withdrawal and a re-insertion where the request now is), or
    // back out through the entry: the track ends and the request passes unchanged.
    const glm::dvec3 oldEntry = pose_.entryMm;
    endTrack();
    pose_.tipMm = requested.tipMm;
    pose_.direction = d;
    const auto entry = lateralMm > settings_.lateralToleranceMm
                           ? findEntry(requested.tipMm, d)
                           : std::optional<glm::dvec3>{};
    if (entry) {
      startTrack(*entry, requested, NeedleEventKind::Reinsertion, events);
    } else {
      events.push_back({NeedleEventKind::Withdrawal, requested.timeS, oldEntry, {}, 0.0});
    }
    return requested;
  }
  ToolState out = requested;
  glm::dvec3 shaft = d;
  const double pivotDeg = angleDeg(pose_.axis, d);
  if (pivotDeg > settings_.maxPivotDeg) {
    shaft = clampToCone(pose_.axis, d, settings_.maxPivotDeg * kDegToRad);
    out.orientation = rotationBetween(d, shaft) * requested.orientation;
    events.push_back({NeedleEventKind::PivotClamped, requested.timeS, pose_.entryMm, {}, pivotDeg});
  }
  out.tipMm = pose_.entryMm + depthMm * shaft;
  pose_.tipMm = out.tipMm;
  pose_.direction = shaft;
  pose_.depthMm = depthMm;
  return out;
}

void NeedleTrack::followFree(const ToolState& requested, std::vector<NeedleEvent>& events) {
  const glm::dvec3 d = pointingOf(requested);
  const auto entry = findEntry(requested.tipMm, d);
  if (entry && !pose_.inserted) {
    startTrack(*entry, requested, NeedleEventKind::SkinEntry, events);
  } else if (entry) {
    // Unconstrained: the shaft is the free pose's line back to the body surface.
    pose_.entryMm = *entry;
    counts_.entryMm = *entry;
    pose_.axis = d;
    pose_.depthMm = glm::length(requested.tipMm - *entry);
  } else if (pose_.inserted) {
    const glm::dvec3 oldEntry = pose_.entryMm;
    endTrack();
    events.push_back({NeedleEventKind::Withdrawal, requested.timeS, oldEntry, {}, 0.0});
  }
  pose_.tipMm = requested.tipMm;
  pose_.direction = d;
}

void NeedleTrack::accumulateShaft(double timeS, std::vector<NeedleEvent>& events) {
  trackDepthMaxMm_ = std::max(trackDepthMaxMm_, pose_.depthMm);
  if (labels_ == nullptr) {
    return;
  }
  const ShaftLengths s = measureShaft(*labels_, pose_.entryMm, pose_.tipMm);
  std::vector<std::pair<double, std::size_t>> fresh;  // (distance from entry, label value)
  for (std::size_t v = 1; v < s.lengthMm.size(); ++v) {
    trackLengthMm_[v] = std::max(trackLengthMm_[v], s.lengthMm[v]);
    if (critical_[v] && !trackPunctured_[v] &&
        s.lengthMm[v] > NeedlePolicy::kPunctureMinLengthMm) {
      trackPunctured_[v] = true;
      fresh.emplace_back(s.firstMm[v], v);
    }
  }
  std::sort(fresh.begin(), fresh.end());
  for (const auto& [distMm, v] : fresh) {
    const glm::dvec3 p = pose_.entryMm + distMm * pose_.direction;
    counts_.punctures.push_back({timeS, labelName_[v], p});
    ++counts_.criticalPunctures;
    events.push_back({NeedleEventKind::CriticalPuncture, timeS, p, labelName_[v], 0.0});
  }
}

NeedleUpdate NeedleTrack::update(const ToolState& requested) {
  if (!firstTimeS_) {
    firstTimeS_ = requested.timeS;
  }
  if (requested.energyOn && !counts_.timeToFirstEnergyS) {
    counts_.timeToFirstEnergyS = requested.timeS - *firstTimeS_;
  }
  NeedleUpdate out;
  out.tool = requested;
  if (!settings_.constrained) {
    followFree(requested, out.events);
  } else if (pose_.inserted) {
    out.tool = constrain(requested, out.events);
  } else {
    const glm::dvec3 d = pointingOf(requested);
    if (const auto entry = findEntry(requested.tipMm, d)) {
      startTrack(*entry, requested, NeedleEventKind::SkinEntry, out.events);
    }
    pose_.tipMm = requested.tipMm;
    pose_.direction = d;
  }
  if (pose_.inserted) {
    accumulateShaft(requested.timeS, out.events);
  }
  const bool down = (requested.buttons & settings_.scanButtonMask) != 0U;
  if (down && !scanButtonDown_) {
    const ControlScan scan = requestScan(requested.timeS);
    out.events.push_back({NeedleEventKind::ControlScan, requested.timeS, scan.centreMm, {}, 0.0});
  }
  scanButtonDown_ = down;
  out.ahead = lookAhead(settings_.lookAheadMm);
  return out;
}

ControlScan NeedleTrack::requestScan(double timeS) {
  const Grid& g = ct_->grid();
  ControlScan s;
  s.timeS = timeS;
  s.axis = glm::normalize(g.direction[2]);
  s.centreMm = firstTimeS_ ? pose_.tipMm : g.centerMm();
  s.slabLengthMm = double(settings_.scanSlices) * settings_.scanSliceThicknessMm;
  const double c = glm::dot(s.centreMm - g.originMm, s.axis);
  s.fromMm = c - 0.5 * s.slabLengthMm;
  s.toMm = c + 0.5 * s.slabLengthMm;
  // Slice k's centre lies at k · spacing along the axis (orthonormal direction matrix); the
  // slab holds the centres in [fromMm, toMm).
  const double kFrom = std::ceil(s.fromMm / g.spacingMm.z);
  const double kTo = std::ceil(s.toMm / g.spacingMm.z) - 1.0;
  s.firstSlice = int(std::clamp(kFrom, 0.0, double(g.size.z)));
  s.lastSlice = int(std::clamp(kTo, -1.0, double(g.size.z - 1)));
  s.dlpMGyCm = settings_.ctdiVolMGy * s.slabLengthMm / 10.0;
  s.tipMm = pose_.tipMm;
  s.direction = pose_.direction;
  s.inserted = pose_.inserted;
  ++counts_.controlScans;
  counts_.doseLengthProductMGyCm += s.dlpMGyCm;
  counts_.scans.push_back(s);
  lastScan_ = s;
  return s;
}

std::optional<CriticalAhead> NeedleTrack::lookAhead(double distanceMm) const {
  if (labels_ == nullptr || !(distanceMm > 0.0) || !firstTimeS_) {
    return std::nullopt;
  }
  std::optional<CriticalAhead> found;
  const glm::dvec3 from = pose_.tipMm;
  walkVoxels(labels_->grid(), from, from + distanceMm * pose_.direction,
             [&](std::size_t i, double t0, double /*t1*/) {
               const std::uint8_t v = (*labels_)[i];
               if (!critical_[v]) {
                 return true;
               }
               found = CriticalAhead{labelName_[v], t0 * distanceMm,
                                     from + (t0 * distanceMm) * pose_.direction};
               return false;
             });
  return found;
}

NeedleReport NeedleTrack::report() const {
  NeedleReport r = counts_;
  r.trackLengthMm = trackDepthMaxMm_;
  for (std::size_t v = 1; v < doneLengthMm_.size(); ++v) {
    const double total = doneLengthMm_[v] + trackLengthMm_[v];
    if (total > 0.0) {
      const std::string name = labelName_[v].empty() ? "label" + std::to_string(v) : labelName_[v];
      r.structuresCrossed[name] += total;
    }
  }
  return r;
}

}  // namespace ablate
