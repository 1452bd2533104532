// libFuzzer target for the scenario loader: the input is a scenario file's text, parsed by the
// strict JSON reader and then by parseScenario. Any exception other than InputError, any crash
// or sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ablate/error.hpp"
#include "json_reader.hpp"
#include "scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json j = ablate::app::parseJsonText(text, "fuzz.json");
    (void)ablate::app::parseScenario(j, "fuzz/fuzz.json");
  } catch (const ablate::InputError&) {
  }
  return 0;
}
