#include "gpu_raycaster.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "ablate/classification.hpp"
#include "raycast_frag.hpp"  // kRaycastFragment, generated from raycast.frag.glsl

namespace ablate::viewer {
namespace {

using render::kColorLut;
using render::kOpacityLut;
using render::kSpecLut;

const char* const kVertex = R"(#version 430 core
void main() {
  // One triangle covering the viewport.
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

// The fragment shader, raycast.frag.glsl, after its #version line and the table constants.
std::string fragmentSource() {
  std::string src = "#version 430 core\n";
  const std::pair<const char*, int> constants[] = {{"kOpacityScale", render::kOpacityScale},
                                                   {"kColorLo", render::kColorLo},
                                                   {"kColorLut", render::kColorLut},
                                                   {"kSpecLut", render::kSpecLut}};
  for (const auto& [name, value] : constants) {
    src += std::string("const int ") + name + " = " + std::to_string(value) + ";\n";
  }
  return src + kRaycastFragment;
}

GLuint compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (ok == 0) {
    std::string log(4096, '\0');
    GLsizei len = 0;
    glGetShaderInfoLog(s, GLsizei(log.size()), &len, log.data());
    glDeleteShader(s);
    throw std::runtime_error("shader does not compile: " + log.substr(0, std::size_t(len)));
  }
  return s;
}

GLuint texture3D(GLenum internal, GLenum format, GLenum type, glm::ivec3 size, const void* data,
                 GLenum filter = GL_NEAREST) {
  GLuint t = 0;
  glGenTextures(1, &t);
  glBindTexture(GL_TEXTURE_3D, t);
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GLint(filter));
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GLint(filter));
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAX_LEVEL, 0);
  glTexImage3D(GL_TEXTURE_3D, 0, GLint(internal), size.x, size.y, size.z, 0, format, type, data);
  return t;
}

// A storage buffer of n values of T (a lookup table), filled later by lutUpload.
template <class T>
GLuint lutBuffer(int n) {
  GLuint b = 0;
  glGenBuffers(1, &b);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, b);
  glBufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(std::size_t(n) * sizeof(T)), nullptr,
               GL_DYNAMIC_DRAW);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
  return b;
}

template <class Table>
void lutUpload(GLuint b, const Table& v) {
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, b);
  glBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, GLsizeiptr(v.size() * sizeof(v[0])), v.data());
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
}

}  // namespace

GLuint linkProgram(const char* vertexSrc, const char* fragmentSrc) {
  const GLuint vs = compile(GL_VERTEX_SHADER, vertexSrc);
  const GLuint fs = compile(GL_FRAGMENT_SHADER, fragmentSrc);
  const GLuint p = glCreateProgram();
  glAttachShader(p, vs);
  glAttachShader(p, fs);
  glLinkProgram(p);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (ok == 0) {
    std::string log(4096, '\0');
    GLsizei len = 0;
    glGetProgramInfoLog(p, GLsizei(log.size()), &len, log.data());
    glDeleteProgram(p);
    throw std::runtime_error("shader program does not link: " + log.substr(0, std::size_t(len)));
  }
  return p;
}

GpuRaycaster::GpuRaycaster(const HuVolume& ct, const ClassVolume& classes, const TissueTable& tissues)
    : n_(ct.grid().size), grid_(ct.grid()), tissues_(tissues) {
  nb_ = (n_ + (kBrick - 1)) / kBrick;
  program_ = linkProgram(kVertex, fragmentSource().c_str());
  glGenVertexArrays(1, &vao_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  const glm::ivec3 p = n_ + 2;
  density_.assign(std::size_t(p.x) * std::size_t(p.y) * std::size_t(p.z), 0);
  // The padding ring stays 0, as in the CPU renderer; uploaded once.
  densityTex_ = texture3D(GL_R8, GL_RED, GL_UNSIGNED_BYTE, p, density_.data(), GL_LINEAR);
  fillTex_ = texture3D(GL_R8UI, GL_RED_INTEGER, GL_UNSIGNED_BYTE, p, density_.data());
  huTex_ = texture3D(GL_R16_SNORM, GL_RED, GL_SHORT, n_, ct.data(), GL_LINEAR);
  classTex_ = texture3D(GL_R8UI, GL_RED_INTEGER, GL_UNSIGNED_BYTE, n_, classes.data());
  brickMax_.assign(std::size_t(nb_.x) * std::size_t(nb_.y) * std::size_t(nb_.z), 0);
  brickDist_.assign(brickMax_.size(), 0);
  glGenBuffers(1, &brickDistBuf_);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, brickDistBuf_);
  glBufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(brickDist_.size() * sizeof(std::uint32_t)),
               brickDist_.data(), GL_DYNAMIC_DRAW);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
  alphaBuf_ = lutBuffer<float>(kOpacityLut);
  colorLutBuf_ = lutBuffer<glm::vec4>(kColorLut);
  specBuf_ = lutBuffer<float>(kSpecLut + 1);
  mixBuf_ = lutBuffer<float>(256);
}

GpuRaycaster::~GpuRaycaster() {
  const GLuint tex[] = {densityTex_, fillTex_, huTex_, classTex_, colorTex_};
  glDeleteTextures(GLsizei(std::size(tex)), tex);
  const GLuint buf[] = {brickDistBuf_, alphaBuf_, colorLutBuf_, specBuf_, mixBuf_};
  glDeleteBuffers(GLsizei(std::size(buf)), buf);
  if (fbo_ != 0) {
    glDeleteFramebuffers(1, &fbo_);
  }
  if (counterBuf_ != 0) {
    glDeleteBuffers(1, &counterBuf_);
  }
  glDeleteVertexArrays(1, &vao_);
  glDeleteProgram(program_);
}

void GpuRaycaster::uploadBricks(const std::vector<BrickBytes>& bricks) {
  if (bricks.empty()) {
    return;
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, kBrick);
  glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, kBrick);
  const std::size_t px = std::size_t(n_.x) + 2;
  const std::size_t pxy = px * (std::size_t(n_.y) + 2);
  std::vector<std::uint8_t> mark(brickMax_.size(), 0);
  for (const BrickBytes& b : bricks) {
    const glm::ivec3 bi(int(b.index % std::uint32_t(nb_.x)),
                        int((b.index / std::uint32_t(nb_.x)) % std::uint32_t(nb_.y)),
                        int(b.index / (std::uint32_t(nb_.x) * std::uint32_t(nb_.y))));
    const glm::ivec3 lo = bi * kBrick;
    const glm::ivec3 size = glm::min(glm::ivec3(kBrick), n_ - lo);
    glBindTexture(GL_TEXTURE_3D, densityTex_);
    glTexSubImage3D(GL_TEXTURE_3D, 0, lo.x + 1, lo.y + 1, lo.z + 1, size.x, size.y, size.z, GL_RED,
                    GL_UNSIGNED_BYTE, b.density.data());
    glBindTexture(GL_TEXTURE_3D, fillTex_);
    glTexSubImage3D(GL_TEXTURE_3D, 0, lo.x + 1, lo.y + 1, lo.z + 1, size.x, size.y, size.z,
                    GL_RED_INTEGER, GL_UNSIGNED_BYTE, b.fill.data());
    for (int k = 0; k < size.z; ++k) {
      for (int j = 0; j < size.y; ++j) {
        for (int i = 0; i < size.x; ++i) {
          density_[std::size_t(lo.x + i + 1) + px * std::size_t(lo.y + j + 1) +
                   pxy * std::size_t(lo.z + k + 1)] =
              b.density[std::size_t(i) + std::size_t(kBrick) * (std::size_t(j) + std::size_t(kBrick) * std::size_t(k))];
        }
      }
    }
    // A brick's maximum covers a one-voxel halo, so its neighbours change with it.
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const glm::ivec3 d = bi + glm::ivec3(dx, dy, dz);
          if (glm::all(glm::greaterThanEqual(d, glm::ivec3(0))) && glm::all(glm::lessThan(d, nb_))) {
            mark[std::size_t(d.x) + std::size_t(nb_.x) * (std::size_t(d.y) + std::size_t(nb_.y) * std::size_t(d.z))] = 1;
          }
        }
      }
    }
  }
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, 0);
  for (std::size_t b = 0; b < mark.size(); ++b) {
    if (mark[b] == 0) {
      continue;
    }
    const glm::ivec3 bi(int(b % std::size_t(nb_.x)), int((b / std::size_t(nb_.x)) % std::size_t(nb_.y)),
                        int(b / (std::size_t(nb_.x) * std::size_t(nb_.y))));
    // Voxels [8b − 1, 8b + 9] per axis, as VolumeRenderer::updateBrickMax.
    const glm::ivec3 lo = glm::max(glm::ivec3(0), bi * kBrick - 1);
    const glm::ivec3 hi = glm::min(n_, (bi + 1) * kBrick + 2);
    std::uint8_t mx = 0;
    for (int k = lo.z; k < hi.z; ++k) {
      for (int j = lo.y; j < hi.y; ++j) {
        for (int i = lo.x; i < hi.x; ++i) {
          mx = std::max(mx, density_[std::size_t(i + 1) + px * std::size_t(j + 1) + pxy * std::size_t(k + 1)]);
        }
      }
    }
    brickMax_[b] = mx;
  }
  distValid_ = false;
  bricksUploaded_ += bricks.size();
}

void GpuRaycaster::setTransferFunction(const render::TransferFunction& tf) {
  tf.validate("transfer");
  tf_ = tf;
  lutsValid_ = false;
}

void GpuRaycaster::buildLuts(double stepVoxels) {
  // The CPU renderer's tables, as classification.hpp computes them.
  opacity_ = render::opacityTable(tf_, stepVoxels);
  lutUpload(alphaBuf_, opacity_.alpha);
  const render::ColorTable color = render::colorTable(tf_);
  std::vector<glm::vec4> color4(color.size());  // std430 pads a vec3 array to vec4
  for (std::size_t i = 0; i < color.size(); ++i) {
    color4[i] = glm::vec4(color[i], 1.0F);
  }
  lutUpload(colorLutBuf_, color4);
  lutsValid_ = true;
  lutStep_ = stepVoxels;
  distValid_ = false;  // the bricks with opacity may have changed
}

void GpuRaycaster::updateBrickDistance() {
  // Chessboard distance transform over the bricks (two raster passes over the 26-neighbourhood,
  // exact for this metric): 0 where a brick's maximum density has opacity.
  const auto at = [&](int x, int y, int z) {
    return std::size_t(x) +
           std::size_t(nb_.x) * (std::size_t(y) + std::size_t(nb_.y) * std::size_t(z));
  };
  constexpr std::uint32_t kFar = 255;
  for (std::size_t b = 0; b < brickMax_.size(); ++b) {
    brickDist_[b] = opacity_.brickVisible[brickMax_[b]] != 0 ? 0 : kFar;
  }
  const auto pass = [&](int dir) {
    const int z0 = dir > 0 ? 0 : nb_.z - 1, y0 = dir > 0 ? 0 : nb_.y - 1,
              x0 = dir > 0 ? 0 : nb_.x - 1;
    for (int z = z0; z >= 0 && z < nb_.z; z += dir) {
      for (int y = y0; y >= 0 && y < nb_.y; y += dir) {
        for (int x = x0; x >= 0 && x < nb_.x; x += dir) {
          std::uint32_t& d = brickDist_[at(x, y, z)];
          if (d == 0) {
            continue;
          }
          // The 13 neighbours already visited in this pass's raster order.
          for (int dz = -1; dz <= 0; ++dz) {
            for (int dy = -1; dy <= 1; ++dy) {
              for (int dx = -1; dx <= 1; ++dx) {
                if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0))) {
                  continue;
                }
                const int nx = x + dir * dx, ny = y + dir * dy, nz = z + dir * dz;
                if (nx < 0 || ny < 0 || nz < 0 || nx >= nb_.x || ny >= nb_.y || nz >= nb_.z) {
                  continue;
                }
                d = std::min(d, brickDist_[at(nx, ny, nz)] + 1);
              }
            }
          }
        }
      }
    }
  };
  pass(1);
  pass(-1);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, brickDistBuf_);
  glBufferSubData(GL_SHADER_STORAGE_BUFFER, 0,
                  GLsizeiptr(brickDist_.size() * sizeof(std::uint32_t)), brickDist_.data());
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
  distValid_ = true;
}

namespace {

// The cut-away's uniforms of raycast.frag.glsl (its box in voxel index coordinates, as the CPU
// renderer's clip; its plane in world mm) and the focus colours.
void setCutawayUniforms(GLuint program, const render::Camera& camera, const render::Cutaway& c) {
  const auto loc = [&](const char* name) { return glGetUniformLocation(program, name); };
  const auto vec3 = [&](const char* name, const glm::dvec3& v) {
    glUniform3f(loc(name), float(v.x), float(v.y), float(v.z));
  };
  glUniform1i(loc("uCutKind"), c.kind == render::CutawayKind::Box     ? 2
                               : c.kind == render::CutawayKind::Plane ? 1
                                                                      : 0);
  vec3("uCutLo", c.boxLo);
  vec3("uCutHi", c.boxHi);
  vec3("uPlaneN", c.normal);
  glUniform1f(loc("uPlaneD"), float(-glm::dot(c.normal, c.pointMm)));
  vec3("uEyeW", camera.eyeMm);
  vec3("uFocusTumour", glm::dvec3(c.tumourColor));
  vec3("uFocusAblatedTumour", glm::dvec3(c.ablatedTumourColor));
  glUniform1f(loc("uFocusTumourA"), c.tumourAlpha);
  vec3("uFocusZone", glm::dvec3(c.zoneColor));
  glUniform1f(loc("uFocusZoneA"), c.zoneAlpha);
  glUniform1f(loc("uFocusShellA"), c.zoneShellAlpha);
}

}  // namespace

void GpuRaycaster::render(const render::Camera& camera, const render::RenderSettings& s,
                          const render::Overlays& o) {
  camera.validate("camera");
  s.validate("render");
  o.cutaway.validate("cutaway");
  if (!lutsValid_ || lutStep_ != s.stepVoxels) {
    buildLuts(s.stepVoxels);
  }
  if (!distValid_) {
    updateBrickDistance();
  }
  if (specShininess_ != s.phong.shininess || specStrength_ != s.phong.specular) {
    lutUpload(specBuf_, render::specularTable(s.phong));
    specShininess_ = s.phong.shininess;
    specStrength_ = s.phong.specular;
  }
  if (mixLength_ != s.gradientMixLengthMm) {
    lutUpload(mixBuf_, render::gradientMixWeights(tissues_, s.gradientMixLengthMm));
    mixLength_ = s.gradientMixLengthMm;
  }
  if (fbo_ == 0 || fbW_ != s.widthPx || fbH_ != s.heightPx) {
    if (fbo_ == 0) {
      glGenFramebuffers(1, &fbo_);
      glGenTextures(1, &colorTex_);
    }
    glBindTexture(GL_TEXTURE_2D, colorTex_);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, s.widthPx, s.heightPx, 0, GL_RGBA, GL_FLOAT, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colorTex_, 0);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw std::runtime_error("the RGBA32F framebuffer is incomplete");
    }
    fbW_ = s.widthPx;
    fbH_ = s.heightPx;
  }
  // The camera as the CPU renderer's View (engine/render/view.hpp) builds it, in double, handed over as float.
  const glm::dvec3 forward = glm::normalize(camera.targetMm - camera.eyeMm);
  const glm::dvec3 right = glm::normalize(glm::cross(forward, camera.up));
  const glm::dvec3 upv = glm::cross(right, forward);
  const bool ortho = camera.projection == render::Projection::Orthographic;
  const double halfH = ortho ? 0.5 * camera.heightMm : std::tan(0.5 * camera.fovDeg * 3.14159265358979323846 / 180.0);
  const double halfW = halfH * double(s.widthPx) / double(s.heightPx);
  const glm::dmat3 w2i = grid_.worldToIndexMatrix();
  const glm::dvec3 eyeIdx = w2i * (camera.eyeMm - grid_.originMm);
  const glm::mat3 w2iF(w2i);
  const glm::mat3 gradToWorld(glm::transpose(w2i));

  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glViewport(0, 0, s.widthPx, s.heightPx);
  glDisable(GL_BLEND);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_SCISSOR_TEST);
  glUseProgram(program_);
  const auto loc = [&](const char* name) { return glGetUniformLocation(program_, name); };
  glUniform3f(loc("uEyeIdx"), float(eyeIdx.x), float(eyeIdx.y), float(eyeIdx.z));
  glUniform3f(loc("uForward"), float(forward.x), float(forward.y), float(forward.z));
  glUniform3f(loc("uRight"), float(right.x), float(right.y), float(right.z));
  glUniform3f(loc("uUp"), float(upv.x), float(upv.y), float(upv.z));
  glUniform1f(loc("uHalfW"), float(halfW));
  glUniform1f(loc("uHalfH"), float(halfH));
  glUniform1i(loc("uOrtho"), ortho ? 1 : 0);
  glUniform2f(loc("uSize"), float(s.widthPx), float(s.heightPx));
  glUniformMatrix3fv(loc("uW2I"), 1, GL_FALSE, glm::value_ptr(w2iF));
  glUniformMatrix3fv(loc("uGradToWorld"), 1, GL_FALSE, glm::value_ptr(gradToWorld));
  glUniform3i(loc("uN"), n_.x, n_.y, n_.z);
  glUniform3i(loc("uNb"), nb_.x, nb_.y, nb_.z);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, brickDistBuf_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, alphaBuf_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, colorLutBuf_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 4, specBuf_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 5, mixBuf_);
  const glm::dvec3 boxHi = glm::dvec3(n_ - 1) - 1e-4;
  glUniform3f(loc("uBoxHi"), float(boxHi.x), float(boxHi.y), float(boxHi.z));
  glUniform1f(loc("uDt"), float(s.stepVoxels * grid_.minSpacingMm()));
  glUniform1i(loc("uJitter"), s.jitter ? 1 : 0);
  glUniform1ui(loc("uJitterSeed"), s.jitterSeed);
  glUniform1i(loc("uShading"), s.shading ? 1 : 0);
  glUniform1i(loc("uGradientMix"), s.gradientMix ? 1 : 0);
  glUniform1i(loc("uCharring"), s.charring ? 1 : 0);
  glUniform1i(loc("uSkip"), s.emptySpaceSkipping ? 1 : 0);
  glUniform1f(loc("uCharStart"), s.charStartFill);
  glUniform1f(loc("uCharDark"), s.charDarkness);
  glUniform1f(loc("uAmbient"), s.phong.ambient);
  glUniform1f(loc("uDiffuse"), s.phong.diffuse);
  glUniform1f(loc("uEarly"), s.earlyTerminationAlpha);
  glUniform3f(loc("uBackground"), s.background.x, s.background.y, s.background.z);
  glUniform1i(loc("uTumour"), o.tumourClass);
  glUniform3f(loc("uTint"), o.tumourTint.x, o.tumourTint.y, o.tumourTint.z);
  glUniform1f(loc("uTintStrength"), o.tumourTintStrength);
  setCutawayUniforms(program_, camera, o.cutaway);
  glUniform1i(loc("uCount"), countSamples_ ? 1 : 0);
  if (countSamples_) {
    if (counterBuf_ == 0) {
      glGenBuffers(1, &counterBuf_);
    }
    const std::uint32_t zero[3] = {0, 0, 0};
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, counterBuf_);
    glBufferData(GL_SHADER_STORAGE_BUFFER, sizeof(zero), zero, GL_DYNAMIC_READ);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, counterBuf_);
  }
  const GLuint units[] = {densityTex_, fillTex_, huTex_, classTex_};
  for (std::size_t u = 0; u < std::size(units); ++u) {
    glActiveTexture(GLenum(GL_TEXTURE0 + u));
    glBindTexture(GL_TEXTURE_3D, units[u]);
  }
  glActiveTexture(GL_TEXTURE0);
  glBindVertexArray(vao_);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  glUseProgram(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (countSamples_) {
    std::uint32_t c[3] = {0, 0, 0};
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, counterBuf_);
    glGetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, sizeof(c), c);
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, 0);
    stats_ = {c[0], c[1], c[2]};
  }
}

render::Image GpuRaycaster::readBack() const {
  render::Image img(fbW_, fbH_);
  std::vector<glm::vec4> rows(std::size_t(fbW_) * std::size_t(fbH_));
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, fbW_, fbH_, GL_RGBA, GL_FLOAT, rows.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  // GL's rows run bottom-up; Image's row 0 is the top.
  for (int y = 0; y < fbH_; ++y) {
    std::copy_n(rows.begin() + std::ptrdiff_t(y) * fbW_, fbW_,
                img.pixels.begin() + std::ptrdiff_t(fbH_ - 1 - y) * fbW_);
  }
  return img;
}

}  // namespace ablate::viewer
