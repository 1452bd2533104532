#pragma once
// Running the `ablate` executable from a test: its exit code and what it printed on stderr.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace ablate::test {

struct CliExit {
  int code = -1;  // the exit status; -1 when it did not exit normally
  std::string err;
};

// Runs `ablate ARGS` (a shell command line; quote what needs it), stdout to /dev/null.
inline CliExit runCli(const std::string& args) {
  static int calls = 0;
  const std::filesystem::path errFile =
      std::filesystem::temp_directory_path() /
      ("ablate_cli_" + std::to_string(::getpid()) + "_" + std::to_string(++calls) + ".err");
  const std::string cmd =
      std::string(ABLATE_EXE) + " " + args + " > /dev/null 2> " + errFile.string();
  const int st = std::system(cmd.c_str());  // NOLINT(concurrency-mt-unsafe): tests run serially
  CliExit e;
  e.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  {
    std::ifstream in(errFile);
    e.err.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::error_code ec;
  std::filesystem::remove(errFile, ec);
  return e;
}

}  // namespace ablate::test
