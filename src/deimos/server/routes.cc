// The HTTP routes of deimos serve: the assets, the client's files, the API.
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

bool Server::Impl::Authorized(std::string_view target, Access access) const {
  if (options.token.empty()) return true;
  const std::string given = Query(target, "token");
  return given == options.token || (access == Access::kWatch && !options.spectator_token.empty() && given == options.spectator_token);
}

Response Server::Impl::Handle(const Request& req) {
  try {
    return Route(req);
  } catch (const std::exception& e) {  // one bad request never takes the server down
    return Respond(req, http::status::internal_server_error, "application/json",
                   ErrorJson(std::string(internal::PathOf(std::string_view(req.target().data(), req.target().size()))) + ": " + e.what()));
  }
}

Response Server::Impl::Route(const Request& req) {
  const std::string target(req.target());
  const std::string path(internal::PathOf(target));
  auto respond = [&](http::status status, std::string_view type, std::string body) { return Respond(req, status, type, std::move(body)); };
  if (path == "/api/annotation" && req.method() == http::verb::post) {
    if (!Authorized(target, Access::kWatch)) return respond(http::status::forbidden, "text/plain", "a token is needed: ?token=...\n");
    auto m = PostedMessage(req.body(), "annotate", "{\"text\": ...}");
    if (!m.ok()) return respond(http::status::bad_request, "application/json", ErrorJson(m.error().message));
    if (!room->Annotate(m->text)) {
      return respond(http::status::conflict, "application/json", ErrorJson("annotation: no episode is being recorded"));
    }
    return respond(http::status::ok, "application/json", nlohmann::json{{"episode", stats.recording.load()}}.dump());
  }
  if (path == "/api/recording" && req.method() == http::verb::post) {
    if (!Authorized(target, Access::kDrive)) {
      return respond(http::status::forbidden, "text/plain", "the operator's token is needed: ?token=...\n");
    }
    auto m = PostedMessage(req.body(), "recording", "{\"record\": true|false, \"task\": ...}");
    if (!m.ok()) return respond(http::status::bad_request, "application/json", ErrorJson(m.error().message));
    if (options.record_db.empty() && m->record) {
      return respond(http::status::conflict, "application/json", ErrorJson("record: this server was started with --no-record"));
    }
    room->SetRecording(m->record, m->task);
    return respond(http::status::ok, "application/json", room->RecordingJson());
  }
  if (req.method() != http::verb::get && req.method() != http::verb::head) {
    return respond(http::status::method_not_allowed, "text/plain", "only GET (and POST /api/recording, /api/annotation)\n");
  }
  if (auto it = assets.find(path); it != assets.end()) return respond(http::status::ok, "model/gltf-binary", it->second);
  if (path.rfind("/api/", 0) == 0) {
    if (!Authorized(target, Access::kWatch)) return respond(http::status::forbidden, "text/plain", "a token is needed: ?token=...\n");
    if (path == "/api/recording") return respond(http::status::ok, "application/json", room->RecordingJson());
    if (path == "/api/episodes" || path.rfind("/api/episodes/", 0) == 0) {
      const ApiReply r = EpisodesReply(options.record_db, room->session().mapping().robot(), path, target);
      return respond(static_cast<http::status>(r.status), "application/json", r.body);
    }
    if (path == "/api/session") {
      nlohmann::json j = {{"protocol", kProtocolVersion},
                          {"rate", room->session().rate()},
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
                          {"late_ticks", stats.late_ticks.load()}};
      return respond(http::status::ok, "application/json", j.dump());
    }
    if (path == "/api/robot" || path == "/api/world" || path == "/api/welcome") {
      nlohmann::json w = nlohmann::json::parse(welcome_spectator);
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
