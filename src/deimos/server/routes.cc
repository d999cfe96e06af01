// The HTTP routes of deimos serve: the assets, the client's files, the API.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deimos/server/episodes_api.h"
#include "deimos/server/protocol.h"
#include "deimos/server/server_impl.h"

namespace deimos::server {

namespace http = boost::beast::http;
namespace fs = std::filesystem;

namespace {

using Response = http::response<http::string_body>;
using Request = http::request<http::string_body>;

std::string_view MimeType(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".glb") return "model/gltf-binary";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".map") return "application/json";
  return "application/octet-stream";
}

// A POST body as the WebSocket message of `type` it stands for, checked the same way.
Result<ClientMessage> PostedMessage(const std::string& text, const char* type, const char* shape) {
  nlohmann::json body = nlohmann::json::parse(text, nullptr, false);
  if (!body.is_object()) return InvalidInput(std::string("body: expected a JSON object ") + shape);
  body["type"] = type;
  return ParseClientMessage(body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

using internal::Access;
using internal::RoomEntry;

Response Respond(const Request& req, http::status status, std::string_view type, std::string body) {
  Response res{status, req.version()};
  res.set(http::field::server, "deimos");
  res.set(http::field::content_type, std::string(type));
  res.set(http::field::cache_control, "no-cache");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

}  // namespace

Response Server::Impl::Handle(const Request& req) {
  try {
    return Route(req);
  } catch (const std::exception& e) {  // one bad request never takes the server down
    return Respond(req, http::status::internal_server_error, "application/json",
                   ErrorJson(std::string(internal::PathOf(std::string_view(req.target().data(), req.target().size()))) + ": " + e.what()));
  }
}

namespace {

// The body of POST /api/rooms: what the new room is made of, by name (each may be left out).
Result<session::Catalog::Made> MadeOf(const session::Catalog& catalog, const std::string& text) {
  nlohmann::json body = text.empty() ? nlohmann::json::object() : nlohmann::json::parse(text, nullptr, false);
  if (!body.is_object()) return InvalidInput("body: expected a JSON object {\"robot\", \"world\", \"task\"} (names from GET /api/rooms)");
  std::string choice[3];
  const char* keys[3] = {"robot", "world", "task"};
  for (auto it = body.begin(); it != body.end(); ++it) {
    const auto k = std::find_if(std::begin(keys), std::end(keys), [&](const char* key) { return it.key() == key; });
    if (k == std::end(keys)) return InvalidInput(it.key() + ": not a field of a room (robot, world, task)");
    if (!it->is_string() || it->get<std::string>().size() > 200) return InvalidInput(it.key() + ": expected a name (a string)");
    choice[k - std::begin(keys)] = it->get<std::string>();
  }
  return catalog.Create(choice[0], choice[1], choice[2]);
}

}  // namespace

Response Server::Impl::RoomsRoute(const Request& req, const std::string& target, const std::string& path) {
  auto respond = [&](http::status status, nlohmann::json body) { return Respond(req, status, "application/json", body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)); };
  auto refuse = [&](http::status status, const std::string& why) { return Respond(req, status, "application/json", ErrorJson(why)); };
  if (path == "/api/rooms") {
    const Access access = AccessOf(nullptr, target);
    if (req.method() == http::verb::get) {
      if (access < Access::kRead) return refuse(http::status::forbidden, "token: a token is needed: ?token=...");
      return Respond(req, http::status::ok, "application/json", RoomsJson());
    }
    if (req.method() != http::verb::post) return refuse(http::status::method_not_allowed, "/api/rooms: GET lists the rooms, POST makes one");
    if (access < Access::kDrive) return refuse(http::status::forbidden, "token: making a room needs the server's --token: ?token=...");
    if (!options.catalog) return refuse(http::status::conflict, "rooms: this server makes no rooms (it was made without a catalog)");
    {
      std::lock_guard lock(mu);
      if (static_cast<int>(rooms.size()) + rooms_starting >= options.max_rooms) {
        return refuse(http::status::service_unavailable, "rooms: the server is full (" + std::to_string(options.max_rooms) +
                                                             " rooms, --max-rooms); join one (GET /api/rooms) or try later");
      }
      ++rooms_starting;
    }
    Diagnostics d;
    auto made = MadeOf(*options.catalog, req.body());
    Result<std::shared_ptr<RoomEntry>> room = made.ok() ? MakeRoom(std::move(made->session), made->task, made->robot, made->world, d)
                                                        : Result<std::shared_ptr<RoomEntry>>(made.error());
    for (const auto& e : d.entries()) std::fprintf(stderr, "deimos serve: new room: warning: %s\n", e.message.c_str());
    if (room.ok() && running) OpenRoom(*room);
    {
      std::lock_guard lock(mu);
      --rooms_starting;
    }
    if (!room.ok()) return refuse(http::status::bad_request, room.error().message);
    if (!running) return refuse(http::status::service_unavailable, "rooms: the server is stopping");
    const RoomEntry& r = **room;
    nlohmann::json j;
    {
      std::lock_guard lock(mu);
      j = {{"room", RoomJson(r)},
           {"token", r.operator_token},
           {"spectator_token", r.spectator_token},
           {"operator_url", "/?room=" + r.id + "&token=" + r.operator_token},
           {"spectator_url", "/?room=" + r.id + "&token=" + r.spectator_token + "&role=spectator"}};
    }
    return respond(http::status::created, j);
  }
  const std::string id = path.substr(std::string("/api/rooms/").size());
  auto room = RoomOf("?room=" + id);
  if (!room || id.empty()) return refuse(http::status::not_found, "room: no room '" + id + "' (GET /api/rooms lists them)");
  const Access access = AccessOf(room.get(), target);
  if (req.method() == http::verb::get) {
    if (access < Access::kRead) return refuse(http::status::forbidden, "token: this room's token is needed: ?token=...");
    std::lock_guard lock(mu);
    return respond(http::status::ok, RoomJson(*room));
  }
  if (req.method() != http::verb::delete_) return refuse(http::status::method_not_allowed, "/api/rooms/ID: GET shows it, DELETE closes it");
  if (access < Access::kDrive) return refuse(http::status::forbidden, "token: closing a room needs its operator's token: ?token=...");
  if (room == main) return refuse(http::status::conflict, "room: the main room closes only with the server");
  CloseRoom(room);
  return respond(http::status::ok, {{"closed", id}});
}

Response Server::Impl::Route(const Request& req) {
  const std::string target(req.target());
  const std::string path(internal::PathOf(target));
  auto respond = [&](http::status status, std::string_view type, std::string body) { return Respond(req, status, type, std::move(body)); };
  if (path == "/api/rooms" || path.rfind("/api/rooms/", 0) == 0) return RoomsRoute(req, target, path);
  // What belongs to one room (?room=ID; none: the main room): its API and its assets.
  std::shared_ptr<RoomEntry> room;
  if (path.rfind("/api/", 0) == 0 || path.ends_with(".glb")) {
    room = RoomOf(target);
    if (!room) {
      return respond(http::status::not_found, "application/json",
                     ErrorJson("room: no room '" + Query(target, "room") + "' (GET /api/rooms lists them; an empty room closes after " +
                               std::to_string(static_cast<int>(options.room_idle_close)) + " s)"));
    }
  }
  const Access access = room ? AccessOf(room.get(), target) : Access::kNone;
  if (path == "/api/annotation" && req.method() == http::verb::post) {
    if (access < Access::kWatch) return respond(http::status::forbidden, "text/plain", "a token of this room is needed: ?token=...\n");
    auto m = PostedMessage(req.body(), "annotate", "{\"text\": ...}");
    if (!m.ok()) return respond(http::status::bad_request, "application/json", ErrorJson(m.error().message));
    if (!room->room->Annotate(m->text)) {
      return respond(http::status::conflict, "application/json", ErrorJson("annotation: no episode is being recorded"));
    }
    return respond(http::status::ok, "application/json", nlohmann::json{{"episode", room->stats.recording.load()}}.dump());
  }
  if (path == "/api/recording" && req.method() == http::verb::post) {
    if (access < Access::kDrive) {
      return respond(http::status::forbidden, "text/plain", "the operator's token is needed: ?token=...\n");
    }
    auto m = PostedMessage(req.body(), "recording", "{\"record\": true|false, \"task\": ...}");
    if (!m.ok()) return respond(http::status::bad_request, "application/json", ErrorJson(m.error().message));
    if (options.record_db.empty() && m->record) {
      return respond(http::status::conflict, "application/json", ErrorJson("record: this server was started with --no-record"));
    }
    room->room->SetRecording(m->record, m->task);
    return respond(http::status::ok, "application/json", room->room->RecordingJson());
  }
  if (req.method() != http::verb::get && req.method() != http::verb::head) {
    return respond(http::status::method_not_allowed, "text/plain",
                   "only GET (and POST /api/recording, /api/annotation, /api/rooms; DELETE /api/rooms/ID)\n");
  }
  if (room) {
    if (auto it = room->assets->find(path); it != room->assets->end()) return respond(http::status::ok, "model/gltf-binary", it->second);
  }
  if (path.rfind("/api/", 0) == 0) {
    if (access < Access::kRead) return respond(http::status::forbidden, "text/plain", "a token is needed: ?token=...\n");
    if (path == "/api/recording") return respond(http::status::ok, "application/json", room->room->RecordingJson());
    if (path == "/api/episodes" || path.rfind("/api/episodes/", 0) == 0 || path == "/api/leaderboard") {
      if (AccessOf(nullptr, target) < Access::kRead) {
        return respond(http::status::forbidden, "text/plain", "the episodes need the server's token: ?token=...\n");
      }
      const ApiReply r = EpisodesReply(options.record_db, room->room->session().mapping().robot(), path, target);
      return respond(static_cast<http::status>(r.status), "application/json", r.body);
    }
    if (path == "/api/session") {
      const ServerStats& stats = room->stats;
      nlohmann::json j = {{"protocol", kProtocolVersion},
                          {"room", room->id},
                          {"rate", room->room->session().rate()},
                          {"ticks", stats.ticks.load()},
                          {"operator", stats.operators.load() > 0},
                          {"spectators", stats.spectators.load()},
                          {"inputs", stats.inputs.load()},
                          {"rejected", stats.rejected.load()},
                          {"recording", stats.recording.load() > 0 ? nlohmann::json(stats.recording.load()) : nlohmann::json()},
                          {"episodes_recorded", stats.episodes_recorded.load()},
                          {"last_tick_ms", stats.last_tick_ms.load()},
                          {"tick_phase", options.tick_phase == TickPhase::kInput ? "input" : "fixed"},
                          {"input_ticks", stats.input_ticks.load()},
                          {"late_ticks", stats.late_ticks.load()},
                          {"missed_ticks", stats.missed_ticks.load()}};
      return respond(http::status::ok, "application/json", j.dump());
    }
    if (path == "/api/robot" || path == "/api/world" || path == "/api/welcome") {
      nlohmann::json w = nlohmann::json::parse(room->welcome_spectator);
      const std::string body = path == "/api/robot" ? w["robot"].dump() : path == "/api/world" ? w["world"].dump() : w.dump();
      return respond(http::status::ok, "application/json", body);
    }
    return respond(http::status::not_found, "text/plain", "no such API: " + path + "\n");
  }
  // Static files of the client, never outside its folder.
  if (options.web_root.empty()) return respond(http::status::not_found, "text/plain", "no web client was built\n");
  if (path.find("..") != std::string::npos || path.find('\\') != std::string::npos || path.find('\0') != std::string::npos ||
      path.empty() || path[0] != '/') {
    return respond(http::status::bad_request, "text/plain", "bad path\n");
  }
  fs::path file = options.web_root / (path == "/" ? std::string("index.html") : path.substr(1));
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(file, ec);
  const fs::path root = fs::weakly_canonical(options.web_root, ec);
  const std::string c = canonical.string(), r = root.string();
  if (ec || c.compare(0, r.size(), r) != 0 || (c.size() > r.size() && c[r.size()] != '/')) {
    return respond(http::status::bad_request, "text/plain", "bad path\n");
  }
  std::ifstream in(canonical, std::ios::binary);
  if (!in || fs::is_directory(canonical)) return respond(http::status::not_found, "text/plain", "not found: " + path + "\n");
  std::ostringstream body;
  body << in.rdbuf();
  return respond(http::status::ok, MimeType(canonical), body.str());
}

}  // namespace deimos::server
