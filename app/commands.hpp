#pragma once
// Each `ablate` subcommand lives in its own cmd_*.cpp and registers itself here. A command's
// callback returns the process exit code: 0 success, 2 bad input, 1 internal error.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace ablate::app {
using CommandRunner = std::function<int()>;
// Adds a subcommand to `app` and returns what runs it when it was chosen.
using CommandRegistrar = CommandRunner (*)(CLI::App& app);

// Option checks that say what was expected; CLI11 puts the option's name in front
// ("--threads: expected an integer in 1..256, got 'abc'"), and the command exits 2.
inline CLI::Validator integerIn(long lo, long hi) {
  const std::string want = "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
  return {[lo, hi, want](std::string& v) -> std::string {
            char* end = nullptr;
            errno = 0;
            const long x = std::strtol(v.c_str(), &end, 10);
            if (v.empty() || end == nullptr || *end != '\0' || errno != 0 || x < lo || x > hi) {
              return want + ", got '" + v + "'";
            }
            return {};
          },
          "INT in " + std::to_string(lo) + ".." + std::to_string(hi)};
}
// A finite number > 0 (NaN, inf and 0 are refused); `unit` is said in the message.
inline CLI::Validator positiveFinite(const std::string& unit) {
  return {[unit](std::string& v) -> std::string {
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            if (v.empty() || end == nullptr || *end != '\0' || !std::isfinite(x) || !(x > 0.0)) {
              return "expected a finite number > 0 " + unit + ", got '" + v + "'";
            }
            return {};
          },
          "NUMBER > 0 " + unit};
}

CommandRunner registerDemo(CLI::App& app);
CommandRunner registerRun(CLI::App& app);
CommandRunner registerValidate(CLI::App& app);
CommandRunner registerRecord(CLI::App& app);
CommandRunner registerDevices(CLI::App& app);
CommandRunner registerPhantom(CLI::App& app);
CommandRunner registerPlant(CLI::App& app);
CommandRunner registerConvert(CLI::App& app);
CommandRunner registerRender(CLI::App& app);
CommandRunner registerBench(CLI::App& app);
CommandRunner registerView(CLI::App& app);
}  // namespace ablate::app
