// libFuzzer target: any byte string fed to the URDF loader yields a model or an error, never a
// crash, a hang or undefined behaviour. Resources are not resolved (no file system access).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "deimos/model/urdf_loader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  deimos::model::UrdfLoadOptions options;
  options.resolve_resources = false;
  deimos::Diagnostics diagnostics;
  auto result = deimos::model::LoadUrdfString(std::string_view(reinterpret_cast<const char*>(data), size),
                                              "fuzz.urdf", options, diagnostics);
  if (result.ok()) {
    // Touch the model so that a malformed one would trip the sanitizers.
    const auto& model = **result;
    for (const auto& joint : model.joints()) (void)model.link(joint.child_link).name.size();
  }
  return 0;
}
