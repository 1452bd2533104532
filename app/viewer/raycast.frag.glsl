// The viewer's ray march (GpuRaycaster), sample for sample the CPU renderer's
// (engine/render/ray_march.hpp): same sample positions (k·dt along the ray clipped to the
// voxel-centre box), trilinear density over the padded bytes, the opacity, colour and
// specular tables of ablate/classification.hpp (uploaded as computed there), the
// post-classified colour of the interpolated HU, tint, charring, gradient and Phong.
// Embedded into the viewer at build time (CMakeLists.txt); gpu_raycaster.cpp prepends the
// #version line and the table constants of classification.hpp (kOpacityScale, kColorLo,
// kColorLut, kSpecLut).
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
// The lookup tables of ablate/classification.hpp, in storage buffers: a texelFetch costs Mesa's
// software rasteriser several times a buffer load (≈ 30 % of a frame for the opacity alone).
layout(std430, binding = 2) readonly buffer AlphaLut { float uAlpha[]; };
layout(std430, binding = 3) readonly buffer ColorLut { vec4 uColor[]; };
layout(std430, binding = 4) readonly buffer SpecLut { float uSpec[]; };
layout(std430, binding = 5) readonly buffer MixLut { float uMix[]; };
out vec4 fragColor;

// Trilinear density (bytes) at an unpadded index position; the texture carries a zero ring.
// Explicit level 0: implicit-LOD fetches are undefined in the ray loop's non-uniform control flow.
float dLin(vec3 p) { return textureLod(uDensity, (p + 1.5) / vec3(uN + 2), 0.0).r * 255.0; }
// Trilinear HU; clamp-to-edge repeats the border like ray_march.hpp's clamped neighbours.
float huLin(vec3 p) { return textureLod(uHu, (p + 0.5) / vec3(uN), 0.0).r * 32767.0; }

// Ray/box clipping, the arithmetic of clipRayToBox in ablate/ray_box.hpp (slab method): the
// part t >= 0 of o + t·d inside [lo, hi], false when the ray misses the box. An axis whose
// |d| <= parallelEps is parallel to its slab: the ray is inside it everywhere or nowhere.
bool clipRayToBox(vec3 o, vec3 d, vec3 lo, vec3 hi, float parallelEps, out float tEnter,
                  out float tExit) {
  float t0 = 0.0;  // rays start at their origin
  float t1 = 3.0e38;
  tEnter = 0.0;
  tExit = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (abs(d[a]) <= parallelEps) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    float ta = (lo[a] - o[a]) / d[a];
    float tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) { float tmp = ta; ta = tb; tb = tmp; }
    t0 = max(t0, ta);
    t1 = min(t1, tb);
  }
  tEnter = t0;
  tExit = t1;
  return t1 > t0;
}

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
  float t1 = 0.0;
  vec3 C = vec3(0.0);
  float A = 0.0;
  uint nSamples = 0u, nShaded = 0u, nSkips = 0u;
  // The box of voxel centres [0, n−1]; |d| < 1e-12 counts as parallel, as in the CPU renderer.
  if (clipRayToBox(oi, di, vec3(0.0), uBoxHi, 1e-12, t0, t1)) {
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
        alpha = uAlpha[int(dLin(pc) * float(kOpacityScale))];
        ++nSamples;
        if (alpha > 0.0) break;
        ++k;
      }
      if (k > kEnd) break;
      vec3 f = pc - vec3(ii);
      ++nShaded;
      ivec3 nI = ii + ivec3(greaterThanEqual(f, vec3(0.5)));
      float huS = huLin(pc);
      int ci = clamp(int(floor(huS + 0.5)) - kColorLo, 0, kColorLut - 1);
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
          // The corner's trilinear weight, as applyCharring's w[k] (ray_march.hpp).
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
        // Σ_c w_c (v[c+e] − v[c−e]) of ray_march.hpp is the trilinear field at p ± e.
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
          float sp = uSpec[min(int(ndl * float(kSpecLut)), kSpecLut)];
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
