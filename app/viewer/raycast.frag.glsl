// The viewer's ray march (GpuRaycaster), sample for sample the CPU renderer's
// (engine/render/ray_march.hpp): same sample positions ((k + jitter)·dt along the ray clipped to the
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
uniform int uJitter;
uniform uint uJitterSeed;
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
// The cut-away (render.hpp's Cutaway): 0 none, 1 plane, 2 box; box in voxel index
// coordinates, plane as dot(uPlaneN, p) + uPlaneD > 0 on its removed side (world mm).
uniform int uCutKind;
uniform vec3 uCutLo;
uniform vec3 uCutHi;
uniform vec3 uPlaneN;
uniform float uPlaneD;
uniform vec3 uEyeW;
uniform vec3 uFocusTumour;
uniform vec3 uFocusAblatedTumour;
uniform float uFocusTumourA;
uniform vec3 uFocusZone;
uniform float uFocusZoneA;
uniform float uFocusShellA;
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

// rayJitter of ablate/classification.hpp: the same 32-bit hash, the same 24-bit fraction.
float rayJitter(uint x, uint y, uint seed) {
  uint h = (x * 0x8DA6B343u) ^ (y * 0xD8163841u) ^ seed;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return float(h >> 8) * (1.0 / 16777216.0);
}

// cutEndMm of ablate/cutaway.hpp: samples at t <= the result lie inside the cut; negative: none.
float cutEnd(vec3 oi, vec3 di, vec3 ow, vec3 dw) {
  if (uCutKind == 2) {
    float a, b;
    return clipRayToBox(oi, di, uCutLo, uCutHi, 0.0, a, b) ? b : -1.0;
  }
  if (uCutKind == 1) {
    float s0 = dot(uPlaneN, ow) + uPlaneD;
    float s1 = dot(uPlaneN, dw);
    if (!(s0 > 0.0)) return -1.0;
    return s1 < 0.0 ? s0 / -s1 : 3.0e38;
  }
  return -1.0;
}
// The focus voxel sets of ray_march.hpp's focusSample (viable tumour solid; ablated tumour and
// zone translucent, denser on their set's boundary): the tumour class (clamped to the grid)
// and the ablated voxels (the padded fill bytes' zero ring needs no clamp).
float tumourAt(ivec3 p) {
  return int(texelFetch(uClass, clamp(p, ivec3(0), uN - 1), 0).r) == uTumour ? 1.0 : 0.0;
}
float zoneAt(ivec3 p) { return texelFetch(uFill, p + 1, 0).r == 255u ? 1.0 : 0.0; }
float focusMember(bool tumour, ivec3 p) { return tumour ? tumourAt(p) : zoneAt(p); }

// shadePhong of ray_march.hpp: Phong with a headlight on the world gradient gw (|n·l|), the
// colour unchanged where the gradient vanishes.
vec3 phong(vec3 col, vec3 gw, vec3 lightDir) {
  float glen = length(gw);
  if (!(glen > 1e-3)) return col;
  float ndl = min(abs(dot(gw, lightDir)) / glen, 1.0);
  float sp = uSpec[min(int(ndl * float(kSpecLut)), kSpecLut)];
  return col * (uAmbient + uDiffuse * ndl) + vec3(sp);
}

void main() {
  float x = gl_FragCoord.x - 0.5;
  float yTop = uSize.y - gl_FragCoord.y - 0.5;  // the CPU image's row (row 0 at the top)
  float u = ((x + 0.5) / uSize.x * 2.0 - 1.0) * uHalfW;
  float v = (1.0 - (yTop + 0.5) / uSize.y * 2.0) * uHalfH;
  vec3 oi;
  vec3 ow;
  vec3 dw;
  if (uOrtho != 0) {
    oi = uEyeIdx + uW2I * (u * uRight + v * uUp);
    ow = uEyeW + u * uRight + v * uUp;
    dw = uForward;
  } else {
    oi = uEyeIdx;
    ow = uEyeW;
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
    float tCut = cutEnd(oi, di, ow, dw);
    float j = uJitter != 0 ? rayJitter(uint(x), uint(yTop), uJitterSeed) : 0.0;
    int k = int(ceil(t0 / uDt - j));
    int kEnd = int(floor(t1 / uDt - j));
    // Two loops: the inner one only finds the next sample with opacity (skipping empty
    // bricks), the outer one shades it. A software rasteriser runs every branch of a loop
    // body for all lanes (masked), so shading inside the search loop would cost every sample.
    while (k <= kEnd) {
      vec3 pc;
      ivec3 ii;
      float alpha = 0.0;
      bool focus = false;
      bool focusTumour = false;
      bool focusZone = false;
      while (k <= kEnd) {
        float tk = (float(k) + j) * uDt;
        pc = clamp(oi + tk * di, vec3(0.0), uBoxHi);
        ii = ivec3(pc);
        if (tk <= tCut) {
          // Inside the cut: only the focus (tumour, ablated zone) is drawn.
          ++nSamples;
          ivec3 nF = ii + ivec3(greaterThanEqual(pc - vec3(ii), vec3(0.5)));
          focusTumour = uTumour >= 0 && tumourAt(nF) > 0.0;
          focusZone = zoneAt(nF) > 0.0;
          if (focusTumour || focusZone) {
            focus = true;
            break;
          }
          ++k;
          continue;
        }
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
            k = max(k + 1, int(ceil(tExit / uDt - j)));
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
      if (focus) {
        float m0 = focusMember(focusTumour, nI - ivec3(1, 0, 0));
        float m1 = focusMember(focusTumour, nI + ivec3(1, 0, 0));
        float m2 = focusMember(focusTumour, nI - ivec3(0, 1, 0));
        float m3 = focusMember(focusTumour, nI + ivec3(0, 1, 0));
        float m4 = focusMember(focusTumour, nI - ivec3(0, 0, 1));
        float m5 = focusMember(focusTumour, nI + ivec3(0, 0, 1));
        bool boundary = min(min(min(m0, m1), min(m2, m3)), min(m4, m5)) == 0.0;
        float fa = focusTumour && !focusZone ? uFocusTumourA
                                             : (boundary ? uFocusShellA : uFocusZoneA);
        vec3 fcol = !focusTumour ? uFocusZone : (focusZone ? uFocusAblatedTumour : uFocusTumour);
        if (uShading != 0) {
          fcol = phong(fcol, uGradToWorld * vec3(m1 - m0, m3 - m2, m5 - m4), lightDir);
        }
        C += (1.0 - A) * fa * fcol;
        A += (1.0 - A) * fa;
        if (A >= uEarly) break;
        ++k;
        continue;
      }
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
        col = phong(col, uGradToWorld * gi, lightDir);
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
