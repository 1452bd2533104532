#include "gpu_raycaster.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/type_ptr.hpp>

namespace ablate::viewer {
namespace {

constexpr int kOpacityScale = 8;  // as renderer.cpp: opacity LUT entries per density byte
constexpr int kOpacityLut = 255 * kOpacityScale + 2;
constexpr int kColorLo = -1024;
constexpr int kColorLut = 4096;
constexpr int kSpecLut = 1024;

const char* const kVertex = R"(#version 430 core
void main() {
  // One triangle covering the viewport.
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

// The ray march of renderer.cpp, sample for sample: same sample positions (k·dt along the ray
// clipped to the voxel-centre box), trilinear density over the padded bytes, LUT opacity,
// post-classified colour of the interpolated HU, tint, charring, gradient and Phong.
const char* const kFragment = R"(#version 430 core
layout(binding = 0) uniform sampler3D uDensity;  // R8, linear: the trilinear density in one fetch
layout(binding = 1) uniform usampler3D uFill;
layout(binding = 2) uniform sampler3D uHu;  // R16_SNORM, linear
layout(binding = 3) uniform usampler3D uClass;
uniform vec3 uEyeIdx;
uniform vec3 uForward;
uniform vec3 uRight;
uniform vec3 uUp;
uniform float uHalfW;
uniform float uHalfH;
uniform int uOrtho;
uniform vec2 uSize;
uniform mat3 uW2I;
uniform mat3 uGradToWorld;
uniform ivec3 uN;
uniform vec3 uBoxHi;
uniform float uDt;
uniform int uFirstPositive;
uniform int uShading;
uniform int uGradientMix;
uniform int uCharring;
uniform int uSkip;
uniform float uCharStart;
uniform float uCharDark;
uniform float uAmbient;
uniform float uDiffuse;
uniform float uEarly;
uniform vec3 uBackground;
uniform int uTumour;
uniform vec3 uTint;
uniform float uTintStrength;
uniform int uCount;
uniform ivec3 uNb;
// Per 8³ brick: the Chebyshev distance, in bricks, to the nearest brick whose maximum density
// (over the brick and a one-voxel halo) has opacity; 0 for such a brick itself.
layout(std430, binding = 1) readonly buffer BrickDistance { uint uBrickDist[]; };
layout(std430, binding = 0) buffer Counters { uint cSamples; uint cShaded; uint cSkips; };
// The lookup tables of renderer.cpp's Prepared, in storage buffers: a texelFetch costs Mesa's
// software rasteriser several times a buffer load (≈ 30 % of a frame for the opacity alone).
layout(std430, binding = 2) readonly buffer AlphaLut { float uAlpha[]; };
layout(std430, binding = 3) readonly buffer ColorLut { vec4 uColor[]; };
layout(std430, binding = 4) readonly buffer SpecLut { float uSpec[]; };
layout(std430, binding = 5) readonly buffer MixLut { float uMix[]; };
out vec4 fragColor;

// Trilinear density (bytes) at an unpadded index position; the texture carries a zero ring.
// Explicit level 0: implicit-LOD fetches are undefined in the ray loop's non-uniform control flow.
float dLin(vec3 p) { return textureLod(uDensity, (p + 1.5) / vec3(uN + 2), 0.0).r * 255.0; }
// Trilinear HU; clamp-to-edge repeats the border like renderer.cpp's clamped neighbours.
float huLin(vec3 p) { return textureLod(uHu, (p + 0.5) / vec3(uN), 0.0).r * 32767.0; }

void main() {
  float x = gl_FragCoord.x - 0.5;
  float yTop = uSize.y - gl_FragCoord.y - 0.5;  // the CPU image's row (row 0 at the top)
  float u = ((x + 0.5) / uSize.x * 2.0 - 1.0) * uHalfW;
  float v = (1.0 - (yTop + 0.5) / uSize.y * 2.0) * uHalfH;
  vec3 oi;
  vec3 dw;
  if (uOrtho != 0) {
    oi = uEyeIdx + uW2I * (u * uRight + v * uUp);
    dw = uForward;
  } else {
    oi = uEyeIdx;
    dw = normalize(uForward + u * uRight + v * uUp);
  }
  vec3 di = uW2I * dw;
  float t0 = 0.0;
  float t1 = 3.0e38;
  for (int a = 0; a < 3; ++a) {
    if (abs(di[a]) < 1e-12) {
      if (oi[a] < 0.0 || oi[a] > uBoxHi[a]) t1 = -1.0;
      continue;
    }
    float ta = (0.0 - oi[a]) / di[a];
    float tb = (uBoxHi[a] - oi[a]) / di[a];
    if (ta > tb) { float tmp = ta; ta = tb; tb = tmp; }
    t0 = max(t0, ta);
    t1 = min(t1, tb);
  }
  vec3 C = vec3(0.0);
  float A = 0.0;
  uint nSamples = 0u, nShaded = 0u, nSkips = 0u;
  if (t1 > t0) {
    vec3 lightDir = -dw;
    int k = int(ceil(t0 / uDt));
    int kEnd = int(floor(t1 / uDt));
    // Two loops: the inner one only finds the next sample with opacity (skipping empty
    // bricks), the outer one shades it. A software rasteriser runs every branch of a loop
    // body for all lanes (masked), so shading inside the search loop would cost every sample.
    while (k <= kEnd) {
      vec3 pc;
      ivec3 ii;
      float alpha = 0.0;
      while (k <= kEnd) {
        float tk = float(k) * uDt;
        pc = clamp(oi + tk * di, vec3(0.0), uBoxHi);
        ii = ivec3(pc);
        if (uSkip != 0) {
          // Every brick of the cube [b − (d−1), b + (d−1)] lacks opacity: jump to where the
          // ray leaves the cube. Skipped samples would all have had alpha 0.
          ivec3 b = ii >> 3;
          int d = int(uBrickDist[b.x + uNb.x * (b.y + uNb.y * b.z)]);
          if (d > 0) {
            vec3 lo = vec3((b - (d - 1)) * 8);
            vec3 hi = vec3((b + d) * 8);
            vec3 tHi = (hi - oi) / di;
            vec3 tLo = (lo - oi) / di;
            float tExit = 3.0e38;
            for (int a = 0; a < 3; ++a) {
              if (di[a] > 1e-12) tExit = min(tExit, tHi[a]);
              else if (di[a] < -1e-12) tExit = min(tExit, tLo[a]);
            }
            k = max(k + 1, int(ceil(tExit / uDt)));
            ++nSkips;
            continue;
          }
        }
        alpha = uAlpha[int(dLin(pc) * 8.0)];
        ++nSamples;
        if (alpha > 0.0) break;
        ++k;
      }
      if (k > kEnd) break;
      vec3 f = pc - vec3(ii);
      ++nShaded;
      ivec3 nI = ii + ivec3(greaterThanEqual(f, vec3(0.5)));
      float huS = huLin(pc);
      int ci = clamp(int(floor(huS + 0.5)) + 1024, 0, 4095);
      vec3 col = uColor[ci].rgb;
      int cNear = int(texelFetch(uClass, nI, 0).r);
      if (uTumour >= 0 && cNear == uTumour) col += (uTint - col) * uTintStrength;
      if (uCharring != 0) {
        float fsum = 0.0;
        float wsum = 0.0;
        ivec3 q = ii + 1;
        for (int c = 0; c < 8; ++c) {
          ivec3 e = ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
          uint b8 = texelFetch(uFill, q + e, 0).r;
          if (b8 == 0u) continue;
          // The corner's trilinear weight, as renderer.cpp's w[c].
          vec3 we = mix(1.0 - f, f, vec3(e));
          float wc = we.x * we.y * we.z;
          fsum += wc * float(b8 == 255u ? 253u : b8 - 1u);
          wsum += wc;
        }
        if (wsum > 0.0) {
          float fl = fsum / (wsum * 253.0);
          float cc = clamp((fl - uCharStart) / (1.0 - uCharStart), 0.0, 1.0);
          col *= 1.0 - uCharDark * cc;
        }
      }
      if (uShading != 0) {
        // Σ_c w_c (v[c+e] − v[c−e]) of renderer.cpp is the trilinear field at p ± e.
        vec3 gi = vec3(dLin(pc + vec3(1, 0, 0)) - dLin(pc - vec3(1, 0, 0)),
                       dLin(pc + vec3(0, 1, 0)) - dLin(pc - vec3(0, 1, 0)),
                       dLin(pc + vec3(0, 0, 1)) - dLin(pc - vec3(0, 0, 1)));
        if (uGradientMix != 0) {
          float wo = uMix[cNear];
          if (wo > 0.0) {
            vec3 gh = vec3(huLin(pc + vec3(1, 0, 0)) - huLin(pc - vec3(1, 0, 0)),
                           huLin(pc + vec3(0, 1, 0)) - huLin(pc - vec3(0, 1, 0)),
                           huLin(pc + vec3(0, 0, 1)) - huLin(pc - vec3(0, 0, 1)));
            gi = (1.0 - wo) * gi + wo * (gh * (255.0 / 1000.0));
          }
        }
        vec3 gw = uGradToWorld * gi;
        float glen = length(gw);
        if (glen > 1e-3) {
          vec3 nrm = -gw / glen;
          float ndl = abs(dot(nrm, lightDir));
          float sp = uSpec[min(int(ndl * 1024.0), 1024)];
          col = col * (uAmbient + uDiffuse * ndl) + vec3(sp);
        }
      }
      C += (1.0 - A) * alpha * col;
      A += (1.0 - A) * alpha;
      if (A >= uEarly) break;
      ++k;
    }
  }
  if (uCount != 0) {
    atomicAdd(cSamples, nSamples);
    atomicAdd(cShaded, nShaded);
    atomicAdd(cSkips, nSkips);
  }
  fragColor = vec4(C + (1.0 - A) * uBackground, A);
}
)";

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

template <class T>
void lutUpload(GLuint b, const std::vector<T>& v) {
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, b);
  glBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, GLsizeiptr(v.size() * sizeof(T)), v.data());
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
    : n_(ct.grid().size), grid_(ct.grid()) {
  nb_ = (n_ + (kBrick - 1)) / kBrick;
  for (const Tissue& t : tissues.tissues) {
    mixAtten_.push_back(float(t.attenuationPerMm));
  }
  mixAtten_.resize(256, 0.0F);
  program_ = linkProgram(kVertex, kFragment);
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
  std::vector<float> alpha(kOpacityLut);
  for (int i = 0; i < kOpacityLut; ++i) {
    const double a1 = tf_.opacity(double(i) / (255.0 * kOpacityScale));
    alpha[std::size_t(i)] = float(1.0 - std::pow(1.0 - a1, stepVoxels));
  }
  firstPositive_ = kOpacityLut;
  for (int i = 0; i < kOpacityLut; ++i) {
    if (alpha[std::size_t(i)] > 0.0F) {
      firstPositive_ = i;
      break;
    }
  }
  lutUpload(alphaBuf_, alpha);
  std::vector<glm::vec4> color(kColorLut);
  for (int i = 0; i < kColorLut; ++i) {
    color[std::size_t(i)] = glm::vec4(tf_.color(double(kColorLo + i)), 1.0F);
  }
  lutUpload(colorLutBuf_, color);
  lutsValid_ = true;
  lutStep_ = stepVoxels;
  distValid_ = false;  // firstPositive_ may have moved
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
    brickDist_[b] = (int(brickMax_[b]) + 1) * kOpacityScale < firstPositive_ ? kFar : 0;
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

void GpuRaycaster::render(const render::Camera& camera, const render::RenderSettings& s,
                          const render::Overlays& o) {
  camera.validate("camera");
  s.validate("render");
  if (!lutsValid_ || lutStep_ != s.stepVoxels) {
    buildLuts(s.stepVoxels);
  }
  if (!distValid_) {
    updateBrickDistance();
  }
  if (specShininess_ != s.phong.shininess || specStrength_ != s.phong.specular) {
    std::vector<float> spec(kSpecLut + 1);
    for (int i = 0; i <= kSpecLut; ++i) {
      spec[std::size_t(i)] = s.phong.specular * std::pow(float(i) / float(kSpecLut), s.phong.shininess);
    }
    lutUpload(specBuf_, spec);
    specShininess_ = s.phong.shininess;
    specStrength_ = s.phong.specular;
  }
  if (mixLength_ != s.gradientMixLengthMm) {
    std::vector<float> mix(256);
    for (std::size_t c = 0; c < 256; ++c) {
      mix[c] = float(std::exp(-double(mixAtten_[c]) * s.gradientMixLengthMm));
    }
    lutUpload(mixBuf_, mix);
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
  // The camera as renderer.cpp's View builds it, in double, handed over as float.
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
  glUniform1i(loc("uFirstPositive"), firstPositive_);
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
