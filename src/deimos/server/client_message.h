#pragma once
/// @file
/// What a client says over the WebSocket (docs/protocol.md, schema docs/protocol.schema.json),
/// and its decoder. Every client message is untrusted: ParseClientMessage checks size, JSON,
/// schema and finite numbers and names the field that is wrong. Depends on nothing but the
/// embody input types and nlohmann::json (the fuzz target links it alone).

#include <cstdint>
#include <string>
#include <string_view>

#include "deimos/common/result.h"
#include "deimos/embody/mapping.h"

namespace deimos::server {

inline constexpr int kProtocolVersion = 1;
/// Client messages larger than this are refused unread (bytes).
inline constexpr size_t kMaxClientMessage = 16 * 1024;

/// What a client can say.
struct ClientMessage {
  enum class Type { kInput, kResetWorld, kPing, kRecording, kAnnotate, kPlayer };
  Type type = Type::kInput;
  bool record = true;           ///< recording: start (true) or stop (false) recording
  std::string task;             ///< recording: the task label of the episodes to come (optional)
  std::string text;             ///< annotate: a note for the episode being recorded; player: the pseudonym
  std::uint64_t seq = 0;        ///< input: the client's counter, echoed in the state (latency)
  embody::OperatorInput input;  ///< input: the person (time is the client's clock, s)
  double client_time = 0;       ///< ping: echoed
};

/// Parses one client message. Errors: `field: why` (e.g. `hands[1].trigger: expected a number
/// in 0 .. 1`), or `message: ...` for size and JSON errors.
Result<ClientMessage> ParseClientMessage(std::string_view text);

}  // namespace deimos::server
