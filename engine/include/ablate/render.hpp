#pragma once
#include <algorithm>
#include <cmath>
// CPU volume ray caster for the two-volume state (paper section 4.2): rays sample V_O (HU) and
// the energy-derived density in lock step with trilinear interpolation; colour comes from a
// colour transfer function on V_O, opacity from an opacity transfer function on the density
// baseline(V_O) · (1 − fill), gradients by central differences on that density, Phong
// shading, front-to-back compositing with early ray termination and empty-space skipping.
//
// Ownership: VolumeRenderer keeps references to the HuVolume and the AblationState it was
// built with (both must outlive it) and owns its derived per-voxel data (density and fill,
// one byte each, padded by one voxel) which it refreshes only for bricks whose
// brickVersion() changed since its last frame, and there only for voxels whose energy changed
// (it keeps a copy of the energy of the bricks that deposition has touched).
//
// Determinism: every pixel is computed by the same code from the same inputs whatever tile or
// thread runs it, so images are bit-identical for any thread count, and an incremental frame
// equals a full frame of the same state.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "ablate/classification.hpp"
#include "ablate/deposition.hpp"
#include "ablate/tissue.hpp"
#include "ablate/tool_state.hpp"

namespace ablate::render {

// RGBA float image, row 0 at the top, pixels row-major. Colour is linear and already
// composited over the render's background; alpha is the accumulated opacity.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<glm::vec4> pixels;
  Image() = default;
  Image(int w, int h, glm::vec4 fill = glm::vec4(0.0F))
      : width(w), height(h), pixels(std::size_t(w) * std::size_t(h), fill) {}
  [[nodiscard]] glm::vec4& at(int x, int y) {
    return pixels[std::size_t(y) * std::size_t(width) + std::size_t(x)];
  }
  [[nodiscard]] const glm::vec4& at(int x, int y) const {
    return pixels[std::size_t(y) * std::size_t(width) + std::size_t(x)];
  }
};

enum class Projection { Perspective, Orthographic };

// A pinhole or orthographic camera in world mm. Pixel (x, y) looks through the centre of its
// square; the image plane spans fovDeg vertically (perspective) or heightMm (orthographic).
struct Camera {
  Projection projection = Projection::Perspective;
  glm::dvec3 eyeMm{0.0, 0.0, 500.0};
  glm::dvec3 targetMm{0.0};
  glm::dvec3 up{0.0, -1.0, 0.0};
  double fovDeg = 30.0;     // perspective: vertical field of view
  double heightMm = 300.0;  // orthographic: height of the view

  static Camera lookAt(const glm::dvec3& eyeMm, const glm::dvec3& targetMm, const glm::dvec3& up,
                       double fovDeg);
  static Camera orthographic(const glm::dvec3& eyeMm, const glm::dvec3& targetMm,
                             const glm::dvec3& up, double heightMm);
  // Perspective camera looking along `viewDir` at the grid's centre, far enough back that the
  // grid's bounding sphere just fits the field of view.
  static Camera framing(const Grid& grid, const glm::dvec3& viewDir, const glm::dvec3& up,
                        double fovDeg);
  void validate(const std::string& where = "camera") const;  // throws InputError
  friend bool operator==(const Camera&, const Camera&) = default;
};

// Piecewise linear transfer functions; x strictly increasing, clamped outside the range.
struct ColorPoint {
  double hu = 0.0;
  glm::vec3 color{1.0F};  // linear RGB
  friend bool operator==(const ColorPoint&, const ColorPoint&) = default;
};
struct ScalarPoint {
  double x = 0.0;
  double y = 0.0;
  friend bool operator==(const ScalarPoint&, const ScalarPoint&) = default;
};

struct TransferFunction {
  // baseline(V_O): the paper's baseline density of intact tissue over HU, in [0, 1].
  std::vector<ScalarPoint> baselineOverHu;
  // Colour over HU (post-classified on the interpolated HU).
  std::vector<ColorPoint> colorOverHu;
  // Opacity per voxel of travel over the energy-derived density in [0, 1].
  std::vector<ScalarPoint> opacityOverDensity;

  [[nodiscard]] double baseline(double hu) const;
  [[nodiscard]] glm::vec3 color(double hu) const;
  [[nodiscard]] double opacity(double density) const;
  void validate(const std::string& where = "transfer") const;  // throws InputError

  // Presets on a CT: tissue above −400 HU is solid; soft tissue reddish, bone ivory.
  static TransferFunction opaqueSurface();    // surface at density 0.5, opacity 1 per voxel
  static TransferFunction semiTransparent();  // 0.1 per voxel: rays cross ~40 voxels of tissue
  // 0.008 per voxel: no ray through a 256³ volume accumulates the early-termination alpha.
  static TransferFunction noEarlyTermination();
  friend bool operator==(const TransferFunction&, const TransferFunction&) = default;
};

// Where the opacity density comes from. Energy: the paper's baseline · (1 − fill).
// BinaryPeel: baseline, or 0 once ablated (the voxel peeling the paper compares against).
enum class OpacitySource { Energy, BinaryPeel };

struct Phong {
  float ambient = 0.3F;
  float diffuse = 0.7F;
  float specular = 0.25F;
  float shininess = 24.0F;
  friend bool operator==(const Phong&, const Phong&) = default;
};

// Focus and context for interior ablation: where a ray is inside the cut-away (ray parameter
// t <= its cut end) the anatomy is removed and only the focus is drawn, classified per sample by
// its nearest voxel: viable tumour (tumour class, not ablated) as a solid object, ablated voxels
// as a translucent pale zone (denser on its boundary, so it reads as a shell), ablated tumour
// in its own translucent colour (so the tumour's outline stays inside the zone); each shaded
// by the gradient of its voxel set. Behind the cut the anatomy is drawn as context.
//   Box: the cut is every sample up to where the ray leaves the box (the box extruded
//        towards the eye), so rays that miss the box are those of a frame without one.
//   Plane: the half-space on the normal's side of the plane (the camera's side) is cut.
enum class CutawayKind { None, Plane, Box };
struct Cutaway {
  CutawayKind kind = CutawayKind::None;
  glm::dvec3 boxLo{0.0};  // Box: continuous voxel index coordinates, lo < hi on every axis
  glm::dvec3 boxHi{0.0};
  glm::dvec3 pointMm{0.0};           // Plane: a point on it, world mm
  glm::dvec3 normal{0.0, 0.0, 1.0};  // Plane: unit world normal pointing into the removed half
  glm::vec3 tumourColor{0.9F, 0.22F, 0.12F};  // linear RGB
  float tumourAlpha = 0.9F;                   // per sample
  glm::vec3 zoneColor{0.97F, 0.95F, 0.86F};  // coagulated tissue turns pale
  float zoneAlpha = 0.05F;                    // per sample inside the zone
  float zoneShellAlpha = 0.3F;                // per sample on its boundary voxels
  // Ablated tumour, lavender; its opacities are the zone's, its shell the tumour's surface.
  glm::vec3 ablatedTumourColor{0.72F, 0.52F, 0.9F};
  void validate(const std::string& where = "cutaway") const;  // throws InputError
  friend bool operator==(const Cutaway&, const Cutaway&) = default;
};

// Overlays drawn inside the ray march (tumour tint, cut-away) and after it (outline, tool,
// beam axis).
struct Overlays {
  int tumourClass = -1;  // tissue class tinted; -1: none
  glm::vec3 tumourTint{0.2F, 0.9F, 0.2F};
  float tumourTintStrength = 0.5F;  // mix towards the tint, in [0, 1]
  bool ablationOutline = false;     // outline the screen projection of ablated voxels
  glm::vec3 outlineColor{1.0F, 0.85F, 0.0F};
  std::optional<ToolState> tool;  // draw the shaft and beam axis of this pose
  double shaftLengthMm = 80.0;    // drawn behind the tip
  double beamLengthMm = 120.0;    // drawn ahead of the tip
  glm::vec3 toolColor{0.8F, 0.8F, 0.9F};
  glm::vec3 beamColor{0.2F, 0.6F, 1.0F};
  double activeTipMm = 0.0;  // > 0: the last part of the shaft (an RF needle's active tip)
  glm::vec3 activeTipColor{1.0F, 0.55F, 0.1F};
  Cutaway cutaway;
};

struct RenderSettings {
  int widthPx = 512;
  int heightPx = 512;
  double stepVoxels = 1.0;            // sample step, in units of the grid's smallest spacing
  // Each pixel's samples start a fraction of a step along its ray, hashed from the pixel and
  // the seed (classification.hpp's rayJitter): the step's aliasing (wood grain, bands) turns
  // into fine noise. The same for any thread count or tiling; false: every ray at k · step.
  bool jitter = true;
  std::uint32_t jitterSeed = 0x2545F491U;
  bool shading = true;                // Phong with a headlight
  bool gradientMix = false;           // mix in V_O's gradient where absorption is low (paper §6)
  double gradientMixLengthMm = 10.0;  // weight of V_O's gradient: exp(−μ · this length)
  bool charring = false;              // darken tissue close to its threshold
  float charStartFill = 0.2F;  // fill at which darkening starts (visible tissue has fill < ~0.7)
  float charDarkness = 0.85F;  // colour lost at fill 1
  OpacitySource opacitySource = OpacitySource::Energy;
  float earlyTerminationAlpha = 0.99F;
  bool emptySpaceSkipping = true;  // never changes the image, only the speed
  glm::vec3 background{0.0F};
  Phong phong;
  int threads = 1;  // >= 1; results do not depend on it
  int tilePx = 16;  // square screen tiles scheduled over threads
  // AVX2/FMA code where the CPU has it; images may differ from the portable code's in the
  // last bits of a colour, never in which samples are taken.
  bool simd = true;
  void validate(const std::string& where = "render") const;  // throws InputError
  friend bool operator==(const RenderSettings&, const RenderSettings&) = default;
};

// What a frame cost; tiles re-rendered and ray samples taken.
struct FrameStats {
  bool incremental = false;
  std::size_t tilesTotal = 0;
  std::size_t tilesRendered = 0;  // tiles with pixels re-rendered
  std::size_t pixelsRendered = 0;
  std::uint64_t samples = 0;
  std::size_t bricksUpdated = 0;    // bricks re-derived (changed energy)
  std::size_t bricksChanged = 0;    // of those, bricks whose derived bytes changed
  std::uint64_t voxelsDerived = 0;  // voxels re-derived (in an update: those whose energy changed)
};

// Classification (derived bytes and lookup tables): classification.hpp.

namespace detail {
struct MarchTables;  // a frame's lookup tables and geometry (engine/render/ray_march.hpp)
struct MarchVolume;  // the volumes a ray reads (engine/render/ray_march.hpp)
struct View;         // a camera reduced to rays and projection (engine/render/view.hpp)
}  // namespace detail

class VolumeRenderer {
 public:
  // `ct` is V_O; it must share the state's grid. Both must outlive the renderer.
  VolumeRenderer(const HuVolume& ct, const AblationState& state, TransferFunction tf);

  void setTransferFunction(TransferFunction tf);
  [[nodiscard]] const TransferFunction& transferFunction() const { return tf_; }

  // Renders every tile (and brings the derived volumes up to date).
  const Image& render(const Camera& camera, const RenderSettings& settings,
                      const Overlays& overlays = {});
  // With the camera, settings and transfer function of the previous frame, re-renders only the
  // pixels whose rays can reach a voxel whose derived bytes changed since that frame (within
  // the screen box of each changed brick's changed voxels, and not stopped by opacity in
  // front of it in the last frame); otherwise a full render.
  const Image& renderIncremental(const Camera& camera, const RenderSettings& settings,
                                 const Overlays& overlays = {});

  [[nodiscard]] const Image& image() const { return out_; }
  // Per pixel: the shading normal (unit, world space) and ray distance in mm where the
  // accumulated opacity first reached 0.5; zero normal and depth −1 where it never did.
  [[nodiscard]] const std::vector<glm::vec3>& surfaceNormals() const { return normals_; }
  [[nodiscard]] const std::vector<float>& surfaceDepthMm() const { return depth_; }
  [[nodiscard]] const FrameStats& lastStats() const { return stats_; }
  // Bytes of derived per-voxel data the renderer holds.
  [[nodiscard]] std::size_t derivedBytes() const;

 private:
  // Voxel index box [lo, hi] of a brick's voxels whose derived bytes changed; empty: lo > hi.
  struct ChangedBox {
    glm::ivec3 lo{1 << 30};
    glm::ivec3 hi{-1};
    [[nodiscard]] bool empty() const { return lo.x > hi.x; }
  };
  // Brings the derived bytes up to date; with `changedBoxes`, also lists the changed voxels
  // of every brick whose bytes changed (all bricks are re-derived when `all`).
  void syncDerived(bool all, int threads, std::vector<ChangedBox>* changedBoxes);
  // Re-derives brick b: all its voxels, or (incremental, with an energy snapshot) only those
  // whose energy differs from the snapshot. Returns the voxels whose bytes changed.
  ChangedBox updateBrick(std::uint32_t b, bool incremental, std::uint64_t& voxelsDerived);
  template <class T>
  ChangedBox updateBrickVoxels(glm::ivec3 lo, glm::ivec3 hi, const T* energy, T* snapshot,
                               bool onlyChanged, std::uint64_t& voxelsDerived);
  void updateBrickMax(int bx, int by, int bz);
  // Marks, per brick (and its halo), whether it holds a voxel of the tumour class: with the
  // ablated bricks they bound the focus codes of a cut-away. Kept while the class stays.
  void updateBrickTumour(int tumourClass);
  // Remakes focusCode_ over the bricks [brickLo, brickHi] that hold the tumour and ablated
  // voxels (empty: lo > hi): the Cutaway classes of their voxels, as a focus sample reads them.
  void updateFocusCodes(const detail::MarchVolume& vol, int tumourClass, const glm::ivec3& brickLo,
                        const glm::ivec3& brickHi);
  // Pixels [x0, x1) × [y0, y1) of one screen tile to render; empty: none.
  struct PixelRect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    [[nodiscard]] bool empty() const { return x0 >= x1 || y0 >= y1; }
  };
  const detail::MarchTables& prepare(const RenderSettings& s);
  // The volumes the rays of a frame with these overlays read (and, with a cut-away, the box
  // its focus samples can draw in).
  detail::MarchVolume marchVolume(const Overlays& o);
  // The screen's tiles, row by row, each with all its pixels.
  static std::vector<PixelRect> tileGrid(const RenderSettings& s);
  // Marks in dirty_, and grows `tiles` over, the pixels whose rays can read a voxel of `box`;
  // false when a corner of the grown box lies behind the eye (then every pixel can).
  bool markChangedPixels(const ChangedBox& box, const detail::View& view, double dt, int tilePx,
                         std::vector<PixelRect>& tiles);
  // Renders, per tile, the pixels of its rectangle (tiles are the unit of scheduling), only
  // those set in `pixelMask` when given.
  void renderTiles(const Camera& camera, const RenderSettings& s, const Overlays& o,
                   const std::vector<PixelRect>& tileRects,
                   const std::vector<std::uint8_t>* pixelMask);
  // Overlays over the volume image; with tile rectangles only where that frame can differ from
  // the last one (the re-rendered pixels and one around them, the last frame's tool pixels).
  void composeOutput(const Camera& camera, const RenderSettings& s, const Overlays& o,
                     const std::vector<PixelRect>* tileRects);

  const HuVolume& ct_;
  const AblationState& state_;
  TransferFunction tf_;
  glm::ivec3 n_{0};
  glm::ivec3 p_{0};                     // padded dimensions (n + 2)
  std::vector<std::uint8_t> density_;   // padded, 0..255
  std::vector<std::uint8_t> fill_;      // padded: 0 air, 1 + fill·253, 255 ablated
  std::vector<std::uint8_t> brickMax_;  // max density over a brick and its +1 halo
  std::vector<std::uint8_t> brickAblated_;
  std::vector<std::uint8_t> brickTumour_;  // see updateBrickTumour
  int brickTumourClass_ = -2;              // the class brickTumour_ marks; -2: not made
  // The focus codes below lag brickAblated_ or brickTumour_: the next cut-away frame makes
  // them again.
  bool focusStale_ = true;
  // The focus voxels' codes (detail::MarchVolume::focusCode) over the index box
  // [focusCodeLo_, focusCodeLo_ + focusCodeDim_), made with the focus box.
  std::vector<std::uint8_t> focusCode_;
  glm::ivec3 focusCodeLo_{0};
  glm::ivec3 focusCodeDim_{0};
  // The box of the tumour and ablated voxels themselves (empty: lo > hi), from the codes.
  glm::ivec3 focusVoxelLo_{1 << 30};
  glm::ivec3 focusVoxelHi_{-1};
  std::vector<std::uint8_t> baseLut_;  // HU + 32768 -> baseline byte
  OpacitySource derivedSource_ = OpacitySource::Energy;
  bool derivedValid_ = false;
  std::uint32_t seenVersion_ = 0;
  // Per brick the energy its derived bytes were last computed from, for bricks that changed
  // since the renderer's first frame (slot in the pools below, or kNoSnapshot): an
  // incremental update re-derives only voxels whose energy differs. Holds 512 energies
  // (float or double, as the state) per brick that deposition has touched.
  static constexpr std::uint32_t kNoSnapshot = ~std::uint32_t{0};
  std::vector<std::uint32_t> snapshotSlot_;
  std::vector<float> snapshotF_;
  std::vector<double> snapshotD_;
  std::uint32_t snapshotCount_ = 0;   // slots given out
  std::uint32_t snapshotFilled_ = 0;  // slots below this hold their brick's energy
  std::shared_ptr<const detail::MarchTables> prepared_;
  std::optional<TransferFunction> preparedTf_;
  std::optional<RenderSettings> preparedSettings_;

  Image raw_;  // composited volume, before the screen-space overlays
  Image out_;
  std::vector<glm::vec3> normals_;
  std::vector<float> depth_;
  std::vector<std::uint8_t> ablatedMask_;  // per pixel: the ray crossed an ablated voxel
  // Per pixel: the index k of the last sample (at (k + jitter) · step) the pixel depends on, where the ray
  // turned opaque or its last one in the volume; -1 where it missed the volume.
  std::vector<std::int32_t> lastSample_;
  std::vector<std::uint8_t> dirty_;  // per pixel, during an incremental frame: re-render
  std::optional<Camera> lastCamera_;
  std::optional<RenderSettings> lastSettings_;
  int lastTumourClass_ = -1;
  glm::vec3 lastTint_{0.0F};
  float lastTintStrength_ = 0.0F;
  Cutaway lastCutaway_;
  // What out_ was composed with: an incremental compose needs the same outline overlay.
  bool composedValid_ = false;
  bool composedOutline_ = false;
  glm::vec3 composedOutlineColor_{0.0F};
  std::vector<std::uint32_t> toolPixels_;  // pixels the last frame's tool overlay wrote
  FrameStats stats_;
};

}  // namespace ablate::render
