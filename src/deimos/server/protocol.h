#pragma once
/// @file
/// The wire protocol between the server and its clients (docs/protocol.md): JSON text messages
/// over one WebSocket. Frames are the robot's (z up, x forward, metres, radians): the client
/// converts WebXR's y-up frames before it sends. Every client message is untrusted: Parse*
/// checks size, JSON, schema and finite numbers and names the field that is wrong.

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
  enum class Type { kInput, kResetWorld, kPing, kRecording, kAnnotate };
  Type type = Type::kInput;
  bool record = true;           ///< recording: start (true) or stop (false) recording
  std::string task;             ///< recording: the task label of the episodes to come (optional)
  std::string text;             ///< annotate: a note for the episode being recorded
  std::uint64_t seq = 0;        ///< input: the client's counter, echoed in the state (latency)
  embody::OperatorInput input;  ///< input: the person (time is the client's clock, s)
  double client_time = 0;       ///< ping: echoed
};

/// Parses one client message. Errors: `field: why` (e.g. `hands[1].trigger: expected a number
/// in 0 .. 1`), or `message: ...` for size and JSON errors.
Result<ClientMessage> ParseClientMessage(std::string_view text);

/// The `welcome` message a client gets first: protocol version, its role, the robot's DOF
/// names and limits, the profile's arms, the world's objects, the tick rate, the asset URLs.
std::string WelcomeJson(const class Session& session, std::string_view role);

/// The `state` message of the last tick. `input_seq` is the last operator input applied.
/// Allocates only for the tick's events (rare) once `out` has grown.
/// `recording`: the episode being recorded (0: none); `recording_state`: "recording",
/// "buffering" (the database is away) or "spilled" (going on in a local file), or null.
void StateJson(const Session& session, std::uint64_t tick, std::uint64_t input_seq, bool operator_connected,
               std::string& out, std::int64_t recording = 0, const char* recording_state = nullptr);

/// An `error` message: {"type":"error","message":...}.
std::string ErrorJson(std::string_view message);

}  // namespace deimos::server
