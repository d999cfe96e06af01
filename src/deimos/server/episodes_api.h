#pragma once
/// @file
/// The recorded episodes over HTTP, for replay (docs/protocol.md): /api/episodes,
/// /api/episodes/N (metadata, events, pick-and-places), /api/episodes/N/frames?from=A&to=B&limit=L
/// (columns; &links=1 adds every link's pose). Each call opens the store for itself, so it may
/// run on any thread; the server runs it off the network thread. No networking here.

#include <string>
#include <string_view>

#include "deimos/model/robot_model.h"

namespace deimos::server {

/// An HTTP reply: status code and JSON body.
struct ApiReply {
  int status = 200;
  std::string body;
};

/// The reply to GET `path` (with its query in `target`) about the episodes in `db` (a SQLite
/// file or a postgresql:// URL; empty: the server keeps none). `robot` is the served robot
/// (links=1 needs the episode's to be the same). Every failure, a store row that is not valid
/// (bad UTF-8, a truncated blob, ...) included, is a 4xx/5xx reply whose body is an error
/// message naming it; never throws.
ApiReply EpisodesReply(const std::string& db, const model::RobotModel& robot, const std::string& path, std::string_view target);

/// The query parameter `key` of a request target, percent-decoded, or "".
std::string Query(std::string_view target, std::string_view key);

}  // namespace deimos::server
