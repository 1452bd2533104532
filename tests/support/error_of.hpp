#pragma once
// The one-line message of the InputError `f` throws, or "(no error)": for tests that check
// what an error names.
#include <string>

#include "ablate/error.hpp"

namespace ablate::testing {
template <class F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}
}  // namespace ablate::testing
