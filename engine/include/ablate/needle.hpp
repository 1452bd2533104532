#pragma once
// The needle as a trainee handles it: a skin entry, a rigid straight track through tissue that
// pivots about the entry, the structures it damages, and CT-guided control scans.
//
// The runner feeds every ToolState a device emits to NeedleTrack::update and uses the
// constrained ToolState it returns in place of the device's. The track reads the CT and the
// labels (it does not own them; they must outlive it) and is a pure function of the ToolState
// sequence and the requestScan calls: the same sequence gives bit-identical results.
// docs/needle.md states the model; scenarios/SCORE.md ("Needle") defines the report fields.
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/tissue.hpp"
#include "ablate/tool_state.hpp"

namespace ablate {

// Scenario key `needle`. validate() throws InputError naming `<where>.<field>`.
struct NeedleSettings {
  bool constrained = true;           // false: poses pass through unchanged, only measured
  double lateralToleranceMm = 2.0;   // tip off the requested shaft line by more: re-insertion
  double maxPivotDeg = 20.0;         // shaft within this angle of the track's entry direction
  // The body surface: a voxel is inside the body when its HU > skinHu, or (skinLabel given)
  // when its label is skinLabel. Exactly one of the two is set.
  std::optional<double> skinHu = -300.0;
  std::string skinLabel;
  double lookAheadMm = 20.0;  // planned-track check: distance ahead of the tip, mm
  // Control scans: an axial slab of scanSlices slices of scanSliceThicknessMm around the tip,
  // along the CT's slice axis (the grid's third index axis), at the stated CTDIvol.
  double ctdiVolMGy = 7.7;
  int scanSlices = 4;
  double scanSliceThicknessMm = 2.5;
  std::uint32_t scanButtonMask = 0;  // a rising edge of (buttons & mask) requests a scan
  void validate(const std::string& where = "needle") const;
};

// Numerical policy of the track (not user settings).
struct NeedlePolicy {
  static constexpr double kPunctureMinLengthMm = 1e-6;  // shaft inside a structure to count
  static constexpr double kParallelEps = 1e-12;         // |cos| margin for degenerate axes
};

// One control scan: the slab it acquired and the needle as the scan saw it.
struct ControlScan {
  double timeS = 0.0;
  glm::dvec3 centreMm{0.0};      // the needle tip (constrained) when the scan was taken
  glm::dvec3 axis{0.0, 0.0, 1.0};  // unit world vector of the CT's slice axis
  double fromMm = 0.0;           // slab extent along axis: dot(x - grid origin, axis) in
  double toMm = 0.0;             //   [fromMm, toMm]; toMm - fromMm = slabLengthMm
  int firstSlice = 0;            // CT slices (index k) whose centres lie in the slab;
  int lastSlice = -1;            //   empty (first > last) when the slab misses the grid
  double slabLengthMm = 0.0;     // scanSlices · scanSliceThicknessMm
  double dlpMGyCm = 0.0;         // ctdiVolMGy · slabLengthMm / 10
  glm::dvec3 tipMm{0.0};         // needle pose at the scan
  glm::dvec3 direction{0.0, 0.0, 1.0};
  bool inserted = false;
  friend bool operator==(const ControlScan&, const ControlScan&) = default;
};

struct NeedlePuncture {
  double timeS = 0.0;
  std::string structure;     // the score.critical name
  glm::dvec3 pointMm{0.0};   // where the shaft first enters it
  friend bool operator==(const NeedlePuncture&, const NeedlePuncture&) = default;
};

// The report's `needle` object (field names as in JSON); SCORE.md defines each.
struct NeedleReport {
  std::optional<glm::dvec3> entryMm;  // the last track's skin entry; empty: never entered
  int insertions = 0;
  int repositionings = 0;
  double trackLengthMm = 0.0;
  std::map<std::string, double> structuresCrossed;  // name -> lengthMm
  int criticalPunctures = 0;
  std::vector<NeedlePuncture> punctures;  // criticalPunctures events, in time order
  int controlScans = 0;
  std::vector<ControlScan> scans;
  double doseLengthProductMGyCm = 0.0;
  std::optional<double> timeToFirstEnergyS;  // from the first pose fed; empty: never on
  friend bool operator==(const NeedleReport&, const NeedleReport&) = default;
};

enum class NeedleEventKind {
  SkinEntry,         // the tip crossed the body surface: a new insertion
  Reinsertion,       // a lateral slip beyond tolerance: withdrawal and re-insertion
  Withdrawal,        // the tip came back out through the entry: the insertion ends
  PivotClamped,      // the requested direction lay outside the pivot cone
  CriticalPuncture,  // the shaft entered a score.critical structure (once per track)
  ControlScan,       // a scan was acquired
};

// The event's name for reports and logs ("skinEntry", "reinsertion", ...).
[[nodiscard]] constexpr const char* needleEventName(NeedleEventKind k) {
  switch (k) {
    case NeedleEventKind::SkinEntry: return "skinEntry";
    case NeedleEventKind::Reinsertion: return "reinsertion";
    case NeedleEventKind::Withdrawal: return "withdrawal";
    case NeedleEventKind::PivotClamped: return "pivotClamped";
    case NeedleEventKind::CriticalPuncture: return "criticalPuncture";
    case NeedleEventKind::ControlScan: return "controlScan";
  }
  return "unknown";
}

struct NeedleEvent {
  NeedleEventKind kind = NeedleEventKind::SkinEntry;
  double timeS = 0.0;
  glm::dvec3 pointMm{0.0};  // entry (SkinEntry, Reinsertion, Withdrawal), tip, or puncture point
  std::string structure;    // CriticalPuncture only
  double requestedPivotDeg = 0.0;  // PivotClamped only: the angle that was asked for
  friend bool operator==(const NeedleEvent&, const NeedleEvent&) = default;
};

// The planned-track warning: the first critical structure on the shaft's extension.
struct CriticalAhead {
  std::string structure;
  double distanceMm = 0.0;  // from the tip along the shaft to where it begins (0: tip in it)
  glm::dvec3 pointMm{0.0};
  friend bool operator==(const CriticalAhead&, const CriticalAhead&) = default;
};

// Where the needle is now.
struct NeedlePose {
  bool inserted = false;
  glm::dvec3 entryMm{0.0};
  glm::dvec3 axis{0.0, 0.0, 1.0};  // the track's entry direction (pivot cone axis)
  glm::dvec3 tipMm{0.0};
  glm::dvec3 direction{0.0, 0.0, 1.0};  // shaft direction, entry towards tip
  double depthMm = 0.0;                 // entry to tip along the shaft
  friend bool operator==(const NeedlePose&, const NeedlePose&) = default;
};

struct NeedleUpdate {
  ToolState tool;                   // constrained pose (the request itself when unconstrained)
  std::vector<NeedleEvent> events;  // in the order they happened
  std::optional<CriticalAhead> ahead;  // within settings.lookAheadMm; empty: none
};

class NeedleTrack {
 public:
  // labels may be null (then skinLabel and critical must be empty); when given it must share
  // the CT's grid. labelValues maps label names to values (1..255); critical holds the
  // score.critical names. Throws InputError naming `<file>: needle.<field>` or
  // `<file>: score.critical[i]`.
  NeedleTrack(const HuVolume& ct, const LabelVolume* labels,
              const std::map<std::string, int>& labelValues,
              const std::vector<std::string>& critical, const NeedleSettings& settings,
              const std::string& file = "");

  // Feeds the next device pose; poses come in time order.
  NeedleUpdate update(const ToolState& requested);
  // Acquires a control scan around the current tip (the grid centre before the first pose).
  ControlScan requestScan(double timeS);

  [[nodiscard]] NeedleReport report() const;
  [[nodiscard]] const NeedlePose& pose() const { return pose_; }
  [[nodiscard]] const std::optional<ControlScan>& lastScan() const { return lastScan_; }
  // The first critical structure within `distanceMm` ahead of the tip along the shaft (the
  // device direction when not inserted).
  [[nodiscard]] std::optional<CriticalAhead> lookAhead(double distanceMm) const;

 private:
  [[nodiscard]] bool insideBody(const glm::dvec3& pointMm) const;
  [[nodiscard]] std::optional<glm::dvec3> findEntry(const glm::dvec3& tipMm,
                                                    const glm::dvec3& direction) const;
  void startTrack(const glm::dvec3& entryMm, const ToolState& pose, NeedleEventKind why,
                  std::vector<NeedleEvent>& events);
  void endTrack();
  ToolState constrain(const ToolState& requested, std::vector<NeedleEvent>& events);
  void accumulateShaft(double timeS, std::vector<NeedleEvent>& events);
  void followFree(const ToolState& requested, std::vector<NeedleEvent>& events);

  const HuVolume* ct_;
  const LabelVolume* labels_;
  NeedleSettings settings_;
  std::array<std::string, 256> labelName_{};  // "" for values without a name
  std::array<bool, 256> critical_{};
  int skinValue_ = -1;  // label value of skinLabel, -1 with skinHu

  NeedlePose pose_;
  std::array<double, 256> doneLengthMm_{};   // per label, summed over finished tracks
  std::array<double, 256> trackLengthMm_{};  // per label, max over the current track's poses
  std::array<bool, 256> trackPunctured_{};
  double trackDepthMaxMm_ = 0.0;
  NeedleReport counts_;  // insertions, punctures, scans, entry, time to energy
  std::optional<double> firstTimeS_;
  bool scanButtonDown_ = false;
  std::optional<ControlScan> lastScan_;
};

}  // namespace ablate
