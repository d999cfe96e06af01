// libFuzzer target: any text given as a world file (JSON) yields a world or an error naming the
// field, never a crash, a hang or undefined behaviour. Its URDFs are looked up beside the
// project's kitchen, so real furniture and objects load too.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "deimos/sim/world.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  deimos::Diagnostics d;
  auto w = deimos::sim::ParseWorld(std::string(reinterpret_cast<const char*>(data), size),
                                   DEIMOS_SOURCE_DIR "/worlds/kitchen/fuzz.json", {}, d);
  if (!w.ok() && w.error().message.empty()) std::abort();
  return 0;
}
