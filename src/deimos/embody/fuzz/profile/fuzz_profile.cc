// libFuzzer target: any text given as a robot profile (JSON) of the project's PR2 yields a
// profile or an error naming the field, never a crash, a hang or undefined behaviour.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "deimos/embody/profile.h"
#include "deimos/model/urdf_loader.h"

namespace {

const deimos::model::RobotModel& Pr2() {
  static const std::shared_ptr<const deimos::model::RobotModel> robot = [] {
    deimos::model::UrdfLoadOptions options;
    options.resolve_resources = false;
    deimos::Diagnostics d;
    auto r = deimos::model::LoadUrdfFile(DEIMOS_SOURCE_DIR "/robots/pr2/pr2.urdf", options, d);
    if (!r.ok()) std::abort();
    return *r;
  }();
  return *robot;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto p = deimos::embody::ParseProfile(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json", Pr2());
  if (!p.ok() && p.error().message.empty()) std::abort();
  return 0;
}
