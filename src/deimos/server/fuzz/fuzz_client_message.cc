// libFuzzer target: any byte string a WebSocket client sends yields a ClientMessage or an error
// naming the field, never a crash, a hang or undefined behaviour; a message that parses has only
// finite numbers.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "deimos/server/client_message.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto m = deimos::server::ParseClientMessage(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!m.ok()) {
    if (m.error().message.empty()) std::abort();  // every refusal says why
    return 0;
  }
  const auto& in = m->input;
  bool finite = std::isfinite(in.time) && in.X_SH.matrix().allFinite() && std::isfinite(m->client_time);
  for (const auto& h : in.hands) {
    finite = finite && h.X_SG.matrix().allFinite() && std::isfinite(h.trigger) && std::isfinite(h.grip) && h.thumbstick.allFinite();
  }
  if (!finite) std::abort();
  return 0;
}
