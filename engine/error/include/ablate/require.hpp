#pragma once
// Range checks for physical parameters: InputError naming the field, the rule and the value.
#include <cmath>
#include <string>

#include "ablate/error.hpp"

namespace ablate {

inline void requireFinite(double v, const std::string& where, const char* unit) {
  if (!std::isfinite(v)) {
    throw InputError(where, std::string("must be finite (") + unit + "), got " + std::to_string(v));
  }
}
inline void requirePositive(double v, const std::string& where, const char* unit) {
  if (!(v > 0.0) || !std::isfinite(v)) {
    throw InputError(where,
                     std::string("must be finite and > 0 ") + unit + ", got " + std::to_string(v));
  }
}
inline void requireNonNegative(double v, const std::string& where, const char* unit) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    throw InputError(where,
                     std::string("must be finite and >= 0 ") + unit + ", got " + std::to_string(v));
  }
}

}  // namespace ablate
