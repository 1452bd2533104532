#pragma once
// A camera reduced to what ray generation and screen projection need.
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "ablate/render.hpp"

namespace ablate::render::detail {

struct View {
  glm::dvec3 eye, forward, right, upv;
  double halfW = 0.0, halfH = 0.0;  // tan-scaled (perspective) or mm (orthographic)
  bool ortho = false;
  int width = 0, height = 0;

  View(const Camera& c, int w, int h) : width(w), height(h) {
    eye = c.eyeMm;
    forward = glm::normalize(c.targetMm - c.eyeMm);
    right = glm::normalize(glm::cross(forward, c.up));
    upv = glm::cross(right, forward);
    ortho = c.projection == Projection::Orthographic;
    const double aspect = double(w) / double(h);
    halfH = ortho ? 0.5 * c.heightMm : std::tan(0.5 * c.fovDeg * 3.14159265358979323846 / 180.0);
    halfW = halfH * aspect;
  }
  // World-space origin and unit direction of pixel (x, y)'s ray.
  void ray(int x, int y, glm::dvec3& origin, glm::dvec3& dir) const {
    const double u = ((double(x) + 0.5) / double(width) * 2.0 - 1.0) * halfW;
    const double v = (1.0 - (double(y) + 0.5) / double(height) * 2.0) * halfH;
    if (ortho) {
      origin = eye + u * right + v * upv;
      dir = forward;
    } else {
      origin = eye;
      dir = glm::normalize(forward + u * right + v * upv);
    }
  }
  // Continuous pixel coordinates of a world point; false when it lies behind the eye.
  bool project(const glm::dvec3& p, double& px, double& py, double& distMm) const {
    const glm::dvec3 v = p - eye;
    const double z = glm::dot(v, forward);
    double u = glm::dot(v, right);
    double w = glm::dot(v, upv);
    if (ortho) {
      distMm = z;
    } else {
      if (z <= 1e-6) {
        return false;
      }
      u /= z;
      w /= z;
      distMm = glm::length(v);
    }
    px = (u / halfW + 1.0) * 0.5 * double(width) - 0.5;
    py = (1.0 - w / halfH) * 0.5 * double(height) - 0.5;
    return true;
  }
};

}  // namespace ablate::render::detail
