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
#include "deimos/server/client_message.h"
#include "deimos/session/session.h"
#include "deimos/session/task_card.h"
#include "deimos/session/task_judge.h"

namespace deimos::server {

/// The `welcome` message a client gets first: protocol version, its role, the robot's DOF
/// names and limits, the profile's arms, the world's objects, the tick rate, the asset URLs.
/// `card`: the task the operator is asked to do (null: the world's whole task).
std::string WelcomeJson(const session::Session& session, std::string_view role, const session::TaskCard* card = nullptr);

/// The `state` message of the last tick. `input_seq` is the last operator input applied.
/// Allocates only for the tick's events (rare) once `out` has grown.
/// `recording`: the episode being recorded (0: none); `recording_state`: "recording",
/// "buffering" (the database is away) or "spilled" (going on in a local file), or null.
/// `task`: the operator's attempt at the world's task (null or not started: `"task": null`).
void StateJson(const session::Session& session, std::uint64_t tick, std::uint64_t input_seq, bool operator_connected,
               std::string& out, std::int64_t recording = 0, const char* recording_state = nullptr,
               const session::TaskProgress* task = nullptr);

/// An `error` message: {"type":"error","message":...}.
std::string ErrorJson(std::string_view message);

}  // namespace deimos::server
