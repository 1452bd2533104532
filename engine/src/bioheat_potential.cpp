// The RF electrode's Joule heat from the electric potential solved on the grid
// (RfSource::Potential). In the quasi-static limit of RF (about 500 kHz) the potential obeys
// ∇·(σ∇φ) = 0. Cell-centred finite volumes like the heat equation: the face between a and b
// conducts G = (A/h)·2σ_aσ_b/(σ_a + σ_b). The electrode's voxels are at φ = 1; ground (the
// return pads, far away) is every voxel beyond a box of policy.potentialMarginVoxels around
// the electrode, or beyond the grid. Solved by conjugate gradients with a Jacobi
// preconditioner, in double, sequentially (bit-identical for any thread count).
//
// The Joule heat of a face is G(φ_a − φ_b)²; a face touching the electrode or ground gives its
// heat to its tissue side, any other face half to each side. A voxel's share is its heat over
// the total, so at the generator's power P (fixed power: the voltage is scaled to it) it takes
// P·share; shares below policy.jouleCutoffOfPeak of the largest are dropped and the rest
// renormalised, so the shares sum to 1 and the ledger stays closed.
#include <algorithm>
#include <cmath>

#include "ablate/error.hpp"
#include "bioheat_detail.hpp"

namespace ablate::detail {

namespace {

struct Region {
  IBox box;
  std::vector<double> sigma;         // per region voxel (0: insulating)
  std::vector<std::uint8_t> fixedV;  // 1: electrode (φ = 1)
  std::vector<double> g[3];          // conductance to the +axis neighbour (or ground), S
  std::vector<double> gLo[3];        // conductance to ground across the −axis face, S
  [[nodiscard]] std::size_t at(glm::ivec3 q) const {
    return std::size_t(q.x) + std::size_t(box.size.x) *
                                  (std::size_t(q.y) + std::size_t(box.size.y) * std::size_t(q.z));
  }
};

double harmonic(double a, double b) {
  return a > 0.0 && b > 0.0 ? 2.0 * a * b / (a + b) : 0.0;
}

Region layRegion(const ClassVolume& classes, const std::vector<ThermalTissue>& tissues,
                 const std::vector<std::size_t>& electrode, int margin) {
  const Grid& grid = classes.grid();
  glm::ivec3 lo(grid.size);
  glm::ivec3 hi(0);
  for (const std::size_t v : electrode) {
    lo = glm::min(lo, grid.indexOf(v));
    hi = glm::max(hi, grid.indexOf(v) + 1);
  }
  Region r;
  r.box = clipToGrid(lo - margin, hi + margin, grid.size);
  const std::size_t n =
      std::size_t(r.box.size.x) * std::size_t(r.box.size.y) * std::size_t(r.box.size.z);
  r.sigma.assign(n, 0.0);
  r.fixedV.assign(n, 0);
  for (int z = 0; z < r.box.size.z; ++z) {
    for (int y = 0; y < r.box.size.y; ++y) {
      for (int x = 0; x < r.box.size.x; ++x) {
        const glm::ivec3 gi = r.box.lo + glm::ivec3(x, y, z);
        const ThermalTissue& t = tissues[classes.at(gi.x, gi.y, gi.z)];
        r.sigma[r.at({x, y, z})] =
            t.role == ThermalRole::Insulating ? 0.0 : t.electricalConductivitySPerM;
      }
    }
  }
  for (const std::size_t v : electrode) {
    r.fixedV[r.at(grid.indexOf(v) - r.box.lo)] = 1;
  }
  const glm::dvec3 sp = grid.spacingMm * 1e-3;
  for (int axis = 0; axis < 3; ++axis) {
    const double areaOverH = sp.x * sp.y * sp.z / (sp[axis] * sp[axis]);
    r.g[axis].assign(n, 0.0);
    r.gLo[axis].assign(n, 0.0);
    for (int z = 0; z < r.box.size.z; ++z) {
      for (int y = 0; y < r.box.size.y; ++y) {
        for (int x = 0; x < r.box.size.x; ++x) {
          glm::ivec3 q(x, y, z);
          const std::size_t i = r.at(q);
          // Ground is the voxel beyond the region, with this voxel's conductivity.
          const double own = r.sigma[i];
          if (q[axis] == 0) {
            r.gLo[axis][i] = areaOverH * own;
          }
          q[axis] += 1;
          const bool inside = q[axis] < r.box.size[axis];
          r.g[axis][i] = areaOverH * (inside ? harmonic(own, r.sigma[r.at(q)]) : own);
        }
      }
    }
  }
  return r;
}

// Calls f(q, i) for every region voxel q (index i) in index order.
template <class F>
void forEachVoxel(const Region& r, F&& f) {
  const glm::ivec3 n = r.box.size;
  for (int z = 0; z < n.z; ++z) {
    for (int y = 0; y < n.y; ++y) {
      for (int x = 0; x < n.x; ++x) {
        const glm::ivec3 q(x, y, z);
        f(q, r.at(q));
      }
    }
  }
}

// y = A x over the free voxels (electrode voxels are fixed, their x ignored as 0).
void apply(const Region& r, const std::vector<double>& x, std::vector<double>& y) {
  const glm::ivec3 n = r.box.size;
  const std::ptrdiff_t st[3] = {1, n.x, std::ptrdiff_t(n.x) * n.y};
  forEachVoxel(r, [&](glm::ivec3 q, std::size_t i) {
    if (r.fixedV[i] != 0) {
      y[i] = 0.0;
      return;
    }
    double sum = 0.0;
    for (int a = 0; a < 3; ++a) {
      sum += r.gLo[a][i] * x[i];
      sum += r.g[a][i] * (x[i] - (q[a] + 1 < n[a] ? x[i + std::size_t(st[a])] : 0.0));
      if (q[a] > 0) {
        const std::size_t j = i - std::size_t(st[a]);
        sum += r.g[a][j] * (x[i] - x[j]);
      }
    }
    y[i] = sum;
  });
}

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    s += a[i] * b[i];
  }
  return s;
}

// Solves for φ with the electrode at 1: A φ_free = b, b the electrode's faces times 1.
std::vector<double> solvePotential(const Region& r, const BioheatPolicy& p, RfVoxels& out) {
  const std::size_t n = r.sigma.size();
  std::vector<double> phi(n, 0.0);
  std::vector<double> fixedOnly(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    fixedOnly[i] = r.fixedV[i] != 0 ? 1.0 : 0.0;
  }
  // b = −A·(the electrode at 1, the free voxels at 0): the free rows' coupling to the
  // electrode. diag: each free voxel's total conductance (Jacobi preconditioner).
  std::vector<double> b(n, 0.0);
  apply(r, fixedOnly, b);
  for (std::size_t i = 0; i < n; ++i) {
    b[i] = r.fixedV[i] != 0 ? 0.0 : -b[i];
  }
  std::vector<double> diag(n, 0.0);
  const glm::ivec3 s = r.box.size;
  const std::ptrdiff_t st[3] = {1, s.x, std::ptrdiff_t(s.x) * s.y};
  forEachVoxel(r, [&](glm::ivec3 q, std::size_t i) {
    double d = 0.0;
    for (int ax = 0; ax < 3; ++ax) {
      d += r.gLo[ax][i] + r.g[ax][i] + (q[ax] > 0 ? r.g[ax][i - std::size_t(st[ax])] : 0.0);
    }
    diag[i] = r.fixedV[i] != 0 ? 0.0 : d;
  });
  auto precondition = [&](const std::vector<double>& res, std::vector<double>& z) {
    for (std::size_t i = 0; i < n; ++i) {
      z[i] = diag[i] > 0.0 ? res[i] / diag[i] : 0.0;
    }
  };
  std::vector<double> res = b;
  std::vector<double> z(n, 0.0);
  std::vector<double> dir(n, 0.0);
  std::vector<double> ad(n, 0.0);
  precondition(res, z);
  dir = z;
  double rz = dot(res, z);
  const double bNorm = std::sqrt(dot(b, b));
  out.iterations = 0;
  out.residual = 0.0;
  if (bNorm > 0.0) {
    double rel = 1.0;
    while (out.iterations < p.potentialMaxIterations) {
      apply(r, dir, ad);
      const double alpha = rz / dot(dir, ad);
      for (std::size_t i = 0; i < n; ++i) {
        phi[i] += alpha * dir[i];
        res[i] -= alpha * ad[i];
      }
      ++out.iterations;
      rel = std::sqrt(dot(res, res)) / bNorm;
      if (rel <= p.potentialTolerance) {
        break;
      }
      precondition(res, z);
      const double rzNext = dot(res, z);
      const double beta = rzNext / rz;
      rz = rzNext;
      for (std::size_t i = 0; i < n; ++i) {
        dir[i] = z[i] + beta * dir[i];
      }
    }
    out.residual = rel;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (r.fixedV[i] != 0) {
      phi[i] = 1.0;
    }
  }
  return phi;
}

}  // namespace

void potentialJoule(const ClassVolume& classes, const std::vector<ThermalTissue>& tissues,
                    const BioheatPolicy& p, RfVoxels& out) {
  const std::vector<std::size_t>& electrode = out.held;
  const Region r = layRegion(classes, tissues, electrode, p.potentialMarginVoxels);
  const std::vector<double> phi = solvePotential(r, p, out);
  const glm::ivec3 s = r.box.size;
  std::vector<double> heat(phi.size(), 0.0);
  const std::ptrdiff_t st[3] = {1, s.x, std::ptrdiff_t(s.x) * s.y};
  forEachVoxel(r, [&](glm::ivec3 q, std::size_t i) {
    for (int a = 0; a < 3; ++a) {
      if (r.fixedV[i] == 0) {
        heat[i] += r.gLo[a][i] * phi[i] * phi[i];  // to ground across the −axis face
      }
      if (q[a] + 1 == s[a]) {
        heat[i] += r.fixedV[i] == 0 ? r.g[a][i] * phi[i] * phi[i] : 0.0;
        continue;
      }
      const std::size_t j = i + std::size_t(st[a]);
      const double d = phi[i] - phi[j];
      const double q2 = r.g[a][i] * d * d;
      if (r.fixedV[i] != 0) {
        heat[j] += q2;
      } else if (r.fixedV[j] != 0) {
        heat[i] += q2;
      } else {
        heat[i] += 0.5 * q2;
        heat[j] += 0.5 * q2;
      }
    }
  });
  const double peak = *std::max_element(heat.begin(), heat.end());
  if (!(peak > 0.0)) {
    throw InputError("rf", "no current flows from the electrode (insulating tissue around it)");
  }
  double kept = 0.0;
  for (double& h : heat) {
    h = h >= p.jouleCutoffOfPeak * peak ? h : 0.0;
    kept += h;
  }
  const Grid& grid = classes.grid();
  out.heat.clear();
  out.sensed.clear();
  forEachVoxel(r, [&](glm::ivec3 q, std::size_t i) {
    if (heat[i] > 0.0) {
      const glm::ivec3 gi = r.box.lo + q;
      const std::size_t v = grid.linear(gi.x, gi.y, gi.z);
      out.heat.emplace_back(v, heat[i] / kept);
      if (heat[i] >= p.sensorShareOfPeak * peak) {
        out.sensed.push_back(v);
      }
    }
  });
}

}  // namespace ablate::detail
