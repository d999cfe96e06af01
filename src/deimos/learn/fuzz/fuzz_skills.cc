// libFuzzer target: any text given as a skill model (skills.json, read by `deimos act`,
// `deimos serve --autonomous`) yields a model or an error naming the field, never a crash, a
// hang or undefined behaviour.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "deimos/learn/skill_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto m = deimos::learn::ParseSkills(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  if (!m.ok() && m.error().message.empty()) std::abort();
  if (m.ok()) {
    // What the executor asks of a parsed model.
    for (const deimos::learn::ObjectSkill& o : m->objects) {
      for (const deimos::learn::GraspCandidate& g : o.grasps) (void)o.grasp_base.Distance2(g.base);
      (void)deimos::learn::ToJson(*m);
    }
  }
  return 0;
}
