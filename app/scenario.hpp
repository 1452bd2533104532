#pragma once
// Scenario format v1 (documented in scenarios/README.md, schema in
// scenarios/scenario.schema.json): what a practice case is made of, parsed and checked
// without touching any volume. Every error names the file and the JSON path.
#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ablate/beam.hpp"
#include "ablate/bioheat.hpp"
#include "ablate/deposition.hpp"
#include "ablate/devices/hid_tool.hpp"
#include "ablate/error.hpp"
#include "ablate/needle.hpp"
#include "ablate/render.hpp"

namespace ablate::app {

// The closed sets of the format, parsed once from their spellings (in brackets) by
// parseScenario; nothing past the scenario boundary compares strings.
enum class Space { LPS, RAS };                                 // "LPS", "RAS"
enum class PhantomKind { LayeredSphere, HardCube, Liver, Slab };  // "layered-sphere", ...
enum class DeviceType { Scripted, Recording, Hid };            // "scripted", "recording", "hid"
enum class TransferPreset { Opaque, SemiTransparent };         // "opaque", "semi-transparent"
enum class PhysicsModel { Energy, Bioheat };                   // "energy", "bioheat"
enum class DamageModel { Arrhenius, Cem43 };                   // "arrhenius", "cem43"
enum class Guidance { Live, Ct };                              // "live", "ct"
enum class CutawayChoice { Auto, Plane, Box, None };           // "auto", "plane", "box", "none"

// physics: which model turns the tool's power into an ablation zone. "energy" (the default,
// also for files without the key) is the paper's energy-threshold model; "bioheat" solves
// Pennes' equation (ablate/bioheat.hpp) and ablates where the damage integral says so.
struct PhysicsSpec {
  PhysicsModel model = PhysicsModel::Energy;
  double bodyTemperatureC = 37.0;
  bool perfusion = true;  // false: ex vivo
  DamageModel damage = DamageModel::Arrhenius;
  bool cooledElectrode = true;  // RF needles: tip held at coolantTemperatureC by internal water
  double coolantTemperatureC = 20.0;
};

struct VolumeSource {
  std::optional<std::filesystem::path> path;  // resolved against the scenario's folder
  std::string seriesUid;                      // DICOM folders with several series
  std::optional<PhantomKind> phantom;         // when there is no path
  int sizeVoxels = 0;                         // phantom size (0: the phantom's default)
  double spacingMm = 0.0;                     // phantom spacing (0: default)
  // "liver" phantom only (0: the phantom's default): tumour radius, vessel radius, and the gap
  // between the tumour's surface and the vessel's wall (0: the tumour touches the vessel).
  double tumourRadiusMm = 0.0;
  double vesselRadiusMm = 0.0;
  std::optional<double> vesselGapMm;
};

struct LabelsSource {
  std::filesystem::path path;
  std::map<int, std::string> names;  // value -> name, added to (and overriding) the file's
};

struct LesionEntry {
  std::string name = "tumour";
  int label = 0;  // 0: the next free label value
  std::array<double, 3> centerMm{};
  std::array<double, 3> radiiMm{};
  double lobulation = 0.0;
  std::uint64_t seed = 1;
  double contrastHu = -40.0;
  double edgeMm = 1.5;
};

struct TissueRule {
  std::string name;
  std::optional<std::string> label;              // label name (label rules win)
  std::optional<std::array<double, 2>> huRange;  // inclusive HU range
  Tissue tissue;         // attenuation, threshold, heat sink
  // Under physics.model "bioheat": the thermal properties, from thermalPreset(thermal, else
  // name; else "blood" for a heat sink, "air" for threshold 0) with the rule's own keys
  // (conductivityWPerMK, ...) on top. Unset: no preset fits and the rule gives no "thermal".
  std::optional<ThermalTissue> thermal;
  std::string jsonPath;  // where it came from, for errors
};

struct DeviceSource {
  DeviceType type = DeviceType::Scripted;
  nlohmann::json keyframes;       // scripted: parsed by ablate::devices::parseKeyframes
  std::filesystem::path path;     // recording file, or hidraw node for "hid" (may be empty)
  double staleAfterS = 0.2;       // safety interlock
  // "hid" only: which pen switch holds energy on, and the reader's read timeout (−1: blocking
  // reads, for emulated devices such as umockdev's, whose preload does not wrap poll()).
  devices::PenEnergySwitch penEnergy = devices::PenEnergySwitch::BarrelSwitch;
  int readTimeoutMs = 50;
  std::string jsonPath = "device";
};

struct CameraSpec {
  bool framing = true;  // no explicit eye: frame the grid from `viewDir`
  render::Projection projection = render::Projection::Perspective;
  std::array<double, 3> eyeMm{};
  std::array<double, 3> targetMm{};
  std::array<double, 3> up{0.0, 0.0, 1.0};
  std::array<double, 3> viewDir{0.0, 1.0, 0.0};  // framing: looking along this world direction
  double fovDeg = 30.0;
  double heightMm = 0.0;  // orthographic
};

struct RenderSpec {
  int widthPx = 512;  // render.widthPx: every scenario's frame is at least 512² by default
  int heightPx = 512;
  CameraSpec camera;
  TransferPreset transfer = TransferPreset::Opaque;
  std::vector<double> framesAtS;    // times at which frames are written (end always)
  bool slices = true;
  int slicesSizePx = 512;  // render.slices.sizePx: the slice views' long side
  double windowHu = 400.0;
  double levelHu = 40.0;
  bool gradientMix = true;
  bool charring = true;
  // The viewer's slices: "live" follow the tip; "ct" (needs a `needle` key) show only the slab
  // of the last control scan, and the 3D view is off.
  Guidance guidance = Guidance::Live;
  CutawayChoice cutaway = CutawayChoice::Auto;  // render.cutaway (session.hpp: the auto rule)
};

struct ScoreSpec {
  std::string tumour;                 // label name; empty: no tumour score
  std::vector<std::string> critical;  // label names
  double marginMm = 5.0;
};

// needle: the tool as a rigid needle (ablate/needle.hpp); absent: today's free pose.
struct NeedleSpec {
  NeedleSettings settings;  // scanButtonMask holds the file's mask | kScanRequestBit
  std::vector<double> scansAtS;  // control scans a script requests, s (increasing)
};

// The ToolState.buttons bit the app sets to request a control scan (a script's scansAtS, the
// viewer's key); above any bit a HID device reports, and recorded with the stream.
inline constexpr std::uint32_t kScanRequestBit = 1U << 31;

struct Scenario {
  std::filesystem::path file;
  std::string name;
  std::string description;
  Space space = Space::LPS;
  VolumeSource volume;
  std::optional<LabelsSource> labels;
  std::vector<LesionEntry> lesions;
  std::string preset;  // tissue preset name (scenarios/presets/<name>.json)
  std::vector<TissueRule> rules;
  BeamSpec beam;
  DepositionSettings deposition;  // kernel, stepMm, cutoffFraction (threads from the CLI)
  EnergyPrecision precision = EnergyPrecision::Float;
  PhysicsSpec physics;
  DeviceSource device;
  double dtS = 1.0;
  double durationS = 60.0;
  RenderSpec render;
  ScoreSpec score;
  std::optional<NeedleSpec> needle;
  // Maps a point or direction given in the scenario's space to LPS world coordinates.
  [[nodiscard]] glm::dvec3 toWorld(const std::array<double, 3>& p) const;
};

// "FILE: PATH": where an error about a scenario field points.
[[nodiscard]] std::string where(const Scenario& s, const std::string& path);
// Runs `f`, rethrowing an InputError from a library call as the scenario field it came from.
template <class F>
auto atField(const Scenario& s, const std::string& path, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const InputError& e) {
    throw InputError(where(s, path), e.what(), e.detail());
  }
}

// Parses and checks a scenario file (no volume is read). Throws InputError.
[[nodiscard]] Scenario parseScenario(const std::filesystem::path& file);
[[nodiscard]] Scenario parseScenario(const nlohmann::json& json, const std::filesystem::path& file);

// Reads a tissue preset file: its rules in order (the first is the background, class 0).
[[nodiscard]] std::vector<TissueRule> readPreset(const std::filesystem::path& file);
// Where presets live: $ABLATE_PRESETS_DIR, else scenarios/presets of the source tree.
[[nodiscard]] std::filesystem::path presetPath(const std::string& name);

}  // namespace ablate::app
