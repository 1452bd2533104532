// The `ablate` command line: one subcommand per cmd_*.cpp (see commands.hpp).
#include <exception>
#include <iostream>
#include <vector>

#include "ablate/error.hpp"
#include "commands.hpp"

int main(int argc, char** argv) {
  using namespace ablate::app;
  CLI::App app{"Ablate: practise tumour ablation on real CT"};
  app.require_subcommand(1);
  const std::vector<CommandRegistrar> registrars = {
      registerRun, registerValidate, registerRecord, registerDemo,
      registerDevices,
      registerPhantom,
      registerPlant,
      registerConvert,
      registerView,
  };
  std::vector<CommandRunner> runners;
  for (auto reg : registrars) runners.push_back(reg(app));
  CLI11_PARSE(app, argc, argv);
  try {
    for (auto& run : runners) {
      const int rc = run();
      if (rc >= 0) return rc;
    }
  } catch (const ablate::InputError& e) {
    std::cerr << "ablate: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "ablate: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
