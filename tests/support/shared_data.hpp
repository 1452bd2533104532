#pragma once
// Tests that read the shared data folder (../shared beside the checkout) skip with a message
// when it is absent (a user's clone) and fail instead when ABLATE_REQUIRE_SHARED_DATA=1
// (.ci/run sets it). Use: ABLATE_REQUIRE_SHARED("data/ct/totalseg-abdomen-3mm");
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace ablate::testing {
inline std::filesystem::path sharedPath(const std::string& rel) {
  return std::filesystem::path(ABLATE_SHARED_DIR) / rel;
}
inline bool sharedDataRequired() {
  const char* v = std::getenv("ABLATE_REQUIRE_SHARED_DATA");
  return v != nullptr && std::string(v) == "1";
}
}  // namespace ablate::testing

#define ABLATE_REQUIRE_SHARED(rel)                                                          \
  do {                                                                                      \
    const auto ablate_p_ = ::ablate::testing::sharedPath(rel);                              \
    if (!std::filesystem::exists(ablate_p_)) {                                              \
      if (::ablate::testing::sharedDataRequired()) {                                        \
        FAIL() << "shared data missing (ABLATE_REQUIRE_SHARED_DATA=1): " << ablate_p_;       \
      } else {                                                                              \
        GTEST_SKIP() << "shared data not found at " << ablate_p_ << "; skipping";           \
      }                                                                                     \
    }                                                                                       \
  } while (0)
