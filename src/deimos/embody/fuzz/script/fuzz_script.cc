// libFuzzer target: any text given as an operator script (JSON) yields a script or an error
// naming the field, never a crash, a hang or undefined behaviour; a script that loads is run
// (a bounded number of inputs) so that what it produces is touched too.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "deimos/embody/script.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto s = deimos::embody::ParseScript(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json",
                                       deimos::RigidTransform::Identity(), 90);
  if (!s.ok()) {
    if (s.error().message.empty()) std::abort();
    return 0;
  }
  for (int i = 0; i < 2000 && !s->op->done(); ++i) {
    const auto& in = s->op->Next();
    if (!in.X_SH.matrix().allFinite() || !std::isfinite(in.time)) std::abort();
  }
  return 0;
}
