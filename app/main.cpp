// The `ablate` command line: one subcommand per cmd_*.cpp (see commands.hpp).
#include <exception>
#include <iostream>
#include <vector>

#include "ablate/error.hpp"
#include "commands.hpp"

namespace {
int runAblate(int argc, char** argv) {
  using namespace ablate::app;
  CLI::App app{"Ablate: practise tumour ablation on real CT"};
  app.require_subcommand(1);
  app.fallthrough();  // --verbose may follow the subcommand
  bool verbose = false;
  app.add_flag("--verbose", verbose,
               "after an error, also print the library's own text (ITK's messages)");
  const std::vector<CommandRegistrar> registrars = {
      registerRun,     registerValidate, registerRecord, registerDevices, registerPhantom,
      registerPlant,   registerConvert,  registerRender, registerBench,   registerView,
      registerDemo,
  };
  std::vector<CommandRunner> runners;
  runners.reserve(registrars.size());
  for (auto reg : registrars) runners.push_back(reg(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; a bad command line is bad input: exit 2, like a bad file.
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    for (auto& run : runners) {
      const int rc = run();
      if (rc >= 0) return rc;
    }
  } catch (const ablate::InputError& e) {
    std::cerr << "ablate: " << e.what() << "\n";
    if (verbose && !e.detail().empty()) {
      std::cerr << e.detail() << "\n";
    }
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "ablate: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    return runAblate(argc, argv);
  } catch (...) {  // setting up the command line itself failed: nothing sensible to print
    std::cerr << "ablate: internal error while starting\n";
    return 1;
  }
}
