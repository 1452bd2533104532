#pragma once
// Two tiers of errors (STYLE.md habit 5):
//  - InputError: bad user input (a file, a scenario field, a parameter). `where()` names the
//    file, JSON path or parameter; `what()` is the full one-line message shown to the user;
//    `detail()` holds a library's own text (ITK's several lines), shown only on request
//    (`ablate --verbose`).
//  - ABLATE_CHECK*: a broken internal invariant; throws InternalError printing both operands.
// The engine never calls exit(); callers decide what an error means.
#include <sstream>
#include <stdexcept>
#include <string>

namespace ablate {

class InputError : public std::runtime_error {
 public:
  InputError(std::string where, const std::string& problem)
      : std::runtime_error(where.empty() ? problem : where + ": " + problem),
        where_(std::move(where)),
        problem_(problem) {}
  InputError(std::string where, const std::string& problem, std::string detail)
      : InputError(std::move(where), problem) {
    detail_ = std::move(detail);
  }
  [[nodiscard]] const std::string& where() const noexcept { return where_; }
  [[nodiscard]] const std::string& problem() const noexcept { return problem_; }
  [[nodiscard]] const std::string& detail() const noexcept { return detail_; }

 private:
  std::string where_;
  std::string problem_;
  std::string detail_;
};

class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace detail {
template <class A, class B>
[[noreturn]] void checkFailed(const char* expr, const A& a, const B& b, const char* file,
                              int line) {
  std::ostringstream os;
  os << file << ":" << line << ": check failed: " << expr << " (" << a << " vs " << b << ")";
  throw InternalError(os.str());
}
[[noreturn]] inline void checkFailed(const char* expr, const char* file, int line) {
  std::ostringstream os;
  os << file << ":" << line << ": check failed: " << expr;
  throw InternalError(os.str());
}
}  // namespace detail

}  // namespace ablate

#define ABLATE_CHECK(cond) \
  ((cond) ? void(0) : ::ablate::detail::checkFailed(#cond, __FILE__, __LINE__))
#define ABLATE_CHECK_OP(a, op, b)                                                                 \
  do {                                                                                            \
    const auto& ablate_a_ = (a);                                                                  \
    const auto& ablate_b_ = (b);                                                                  \
    if (!(ablate_a_ op ablate_b_))                                                                \
      ::ablate::detail::checkFailed(#a " " #op " " #b, ablate_a_, ablate_b_, __FILE__, __LINE__); \
  } while (0)
#define ABLATE_CHECK_EQ(a, b) ABLATE_CHECK_OP(a, ==, b)
#define ABLATE_CHECK_LT(a, b) ABLATE_CHECK_OP(a, <, b)
#define ABLATE_CHECK_LE(a, b) ABLATE_CHECK_OP(a, <=, b)
#define ABLATE_CHECK_GE(a, b) ABLATE_CHECK_OP(a, >=, b)
