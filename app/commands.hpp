#pragma once
// Each `ablate` subcommand lives in its own cmd_*.cpp and registers itself here. A command's
// callback returns the process exit code: 0 success, 2 bad input, 1 internal error.
#include <functional>

#include <CLI/CLI.hpp>

namespace ablate::app {
using CommandRunner = std::function<int()>;
// Adds a subcommand to `app` and returns what runs it when it was chosen.
using CommandRegistrar = CommandRunner (*)(CLI::App& app);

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
