#pragma once
// GPU ray casting of the two-volume state in a fragment shader, with the CPU renderer's
// classification (its tables, ablate/classification.hpp), gradient mix, charring, tumour tint
// and Phong shading (engine/render/ray_march.hpp); the shader is raycast.frag.glsl:
// V_O (HU), the tissue classes and the derived density/fill bytes live in 3D textures; the
// derived bytes change only brick by brick through glTexSubImage3D. Renders into an RGBA32F
// framebuffer of RenderSettings' size. Needs a current OpenGL 4.3 core context.
#include <cstdint>
#include <vector>

#include "ablate/render.hpp"
#include "gl.hpp"
#include "live_session.hpp"

namespace ablate::viewer {

// What the shader did in one frame, summed over pixels (only while counting).
struct GpuStats {
  std::uint64_t samples = 0;  // density samples taken
  std::uint64_t shaded = 0;   // of those, samples with opacity (classified, shaded)
  std::uint64_t skips = 0;    // empty-space jumps
};

class GpuRaycaster {
 public:
  // Uploads V_O and the classes once; `ct`'s grid must be `state`'s. Throws std::runtime_error
  // when a shader does not compile.
  GpuRaycaster(const HuVolume& ct, const ClassVolume& classes, const TissueTable& tissues);
  ~GpuRaycaster();
  GpuRaycaster(const GpuRaycaster&) = delete;
  GpuRaycaster& operator=(const GpuRaycaster&) = delete;

  // Writes the bricks' bytes into the density and fill textures (one glTexSubImage3D each)
  // and refreshes the brick maxima the empty-space skip reads.
  void uploadBricks(const std::vector<BrickBytes>& bricks);
  void setTransferFunction(const render::TransferFunction& tf);
  [[nodiscard]] const render::TransferFunction& transferFunction() const { return tf_; }

  // Ray casts into the offscreen framebuffer (tumour tint from `overlays`; the screen-space
  // outline and tool are drawn by the viewer).
  void render(const render::Camera& camera, const render::RenderSettings& settings,
              const render::Overlays& overlays);
  [[nodiscard]] GLuint colorTexture() const { return colorTex_; }
  [[nodiscard]] GLuint framebuffer() const { return fbo_; }
  // The last frame as an Image (row 0 at the top), read back from the framebuffer.
  [[nodiscard]] render::Image readBack() const;
  [[nodiscard]] std::uint64_t bricksUploaded() const { return bricksUploaded_; }
  // Counts samples in the shader (atomic counters; slower, for benchmarks and tests).
  void setCountSamples(bool on) { countSamples_ = on; }
  [[nodiscard]] const GpuStats& lastStats() const { return stats_; }

 private:
  void buildLuts(double stepVoxels);
  void updateBrickDistance();

  glm::ivec3 n_{0};
  glm::ivec3 nb_{0};
  Grid grid_;
  TissueTable tissues_;  // for the gradient-mix weights
  render::TransferFunction tf_;
  bool lutsValid_ = false;
  double lutStep_ = -1.0;
  render::OpacityTable opacity_;  // the uploaded opacity table (and its bricks with opacity)
  std::vector<std::uint8_t> density_;  // CPU mirror, padded (n + 2), for the brick maxima
  std::vector<std::uint8_t> brickMax_;
  std::vector<std::uint32_t> brickDist_;  // see the shader's uBrickDist
  bool distValid_ = false;
  std::uint64_t bricksUploaded_ = 0;
  int fbW_ = 0, fbH_ = 0;

  GLuint program_ = 0, vao_ = 0;
  GLuint densityTex_ = 0, fillTex_ = 0, huTex_ = 0, classTex_ = 0, brickDistBuf_ = 0;
  GLuint alphaBuf_ = 0, colorLutBuf_ = 0, specBuf_ = 0, mixBuf_ = 0;  // lookup tables (SSBOs)
  GLuint fbo_ = 0, colorTex_ = 0;
  GLuint counterBuf_ = 0;
  bool countSamples_ = false;
  GpuStats stats_;
  float specShininess_ = -1.0F, specStrength_ = -1.0F;
  double mixLength_ = -1.0;
};

// Compiles and links a vertex + fragment program; throws std::runtime_error with the log.
GLuint linkProgram(const char* vertexSrc, const char* fragmentSrc);

}  // namespace ablate::viewer
