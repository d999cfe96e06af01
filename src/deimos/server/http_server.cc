#include "deimos/server/http_server.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <openssl/pem.h>
#include <openssl/x509v3.h>
#include <optional>
#include <type_traits>
#include <algorithm>
#include <chrono>
#include <ctime>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/rig/gltf_export.h"
#include "deimos/record/export.h"
#include "deimos/record/store.h"
#include "deimos/server/protocol.h"
#include "deimos/server/recording.h"

namespace deimos::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
namespace fs = std::filesystem;

Result<SelfSignedCertificate> MakeSelfSignedCertificate(const std::vector<std::string>& hosts) {
  auto fail = [](const char* what) { return Error{ErrorCode::kIo, std::string("making a self-signed certificate: ") + what}; };
  EVP_PKEY* key = EVP_EC_gen("P-256");
  if (!key) return fail("EC key generation failed");
  X509* cert = X509_new();
  SelfSignedCertificate out;
  std::optional<Error> error;
  do {
    if (!cert) { error = fail("X509_new failed"); break; }
    X509_set_version(cert, 2);
    ASN1_INTEGER_set(X509_get_serialNumber(cert), static_cast<long>(std::time(nullptr)));
    X509_gmtime_adj(X509_getm_notBefore(cert), -3600);
    X509_gmtime_adj(X509_getm_notAfter(cert), 365L * 24 * 3600);
    X509_set_pubkey(cert, key);
    X509_NAME* name = X509_get_subject_name(cert);
    X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("Deimos"), -1, -1, 0);
    X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>(hosts.empty() ? "localhost" : hosts[0].c_str()), -1, -1, 0);
    X509_set_issuer_name(cert, name);
    std::string san;
    for (const std::string& h : hosts) {
      boost::system::error_code ec;
      net::ip::make_address(h, ec);
      san += (san.empty() ? "" : ",") + std::string(ec ? "DNS:" : "IP:") + h;
    }
    if (!san.empty()) {
      X509V3_CTX ctx;
      X509V3_set_ctx_nodb(&ctx);
      X509V3_set_ctx(&ctx, cert, cert, nullptr, nullptr, 0);
      X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, NID_subject_alt_name, san.c_str());
      if (!ext) { error = fail("bad subject alternative name"); break; }
      X509_add_ext(cert, ext, -1);
      X509_EXTENSION_free(ext);
    }
    if (!X509_sign(cert, key, EVP_sha256())) { error = fail("signing failed"); break; }
    auto pem = [](auto write) {
      BIO* bio = BIO_new(BIO_s_mem());
      write(bio);
      char* data = nullptr;
      const long n = BIO_get_mem_data(bio, &data);
      std::string text(data, static_cast<size_t>(n));
      BIO_free(bio);
      return text;
    };
    out.cert_pem = pem([&](BIO* b) { PEM_write_bio_X509(b, cert); });
    out.key_pem = pem([&](BIO* b) { PEM_write_bio_PrivateKey(b, key, nullptr, nullptr, 0, nullptr, nullptr); });
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    X509_digest(cert, EVP_sha256(), md, &len);
    char hex[4];
    for (unsigned i = 0; i < len; ++i) {
      std::snprintf(hex, sizeof hex, i ? ":%02X" : "%02X", md[i]);
      out.fingerprint += hex;
    }
  } while (false);
  X509_free(cert);
  EVP_PKEY_free(key);
  if (error) return *error;
  return out;
}

bool IsLoopback(const std::string& address) {
  if (address == "localhost") return true;
  boost::system::error_code ec;
  const auto a = net::ip::make_address(address, ec);
  return !ec && a.is_loopback();
}

namespace {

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

// The query parameter `key` of a request target, or "".
std::string Query(std::string_view target, std::string_view key) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return {};
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    const std::string_view item = rest.substr(0, amp);
    const size_t eq = item.find('=');
    if (item.substr(0, eq) == key) return std::string(eq == std::string_view::npos ? std::string_view() : item.substr(eq + 1));
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return {};
}

std::string_view PathOf(std::string_view target) { return target.substr(0, target.find('?')); }

// What the loop broadcasts to: a WebSocket client over plain TCP or TLS.
class Client {
 public:
  virtual ~Client() = default;
  virtual void Queue(std::shared_ptr<const std::string> message, bool is_state) = 0;
  virtual void Close() = 0;
};

}  // namespace

struct Server::Impl {
  ServerOptions options;
  std::unique_ptr<Session> session;
  ServerStats stats;
  std::map<std::string, std::string> assets;  // path -> glb bytes
  std::string welcome_operator, welcome_spectator;

  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  std::thread io_thread, tick_thread;
  std::atomic<bool> running{false};
  std::atomic<bool> stopped{false};

  // Shared between the network thread and the tick thread.
  std::mutex mu;
  std::vector<std::weak_ptr<Client>> clients;
  std::weak_ptr<Client> operator_connection;
  std::optional<net::ssl::context> tls;  // with --tls-*
  std::string tls_fingerprint;
  ClientMessage latest;       // the operator's latest input
  bool have_input = false;    // since the operator connected
  bool reset_requested = false;
  mutable std::mutex times_mu;
  std::vector<double> tick_ms;  // ring of the last kTickTimes
  static constexpr size_t kTickTimes = 100000;

  void Accept();
  void TickLoop();
  std::unique_ptr<record::Recorder> recorder;  // tick thread only
  std::string task;                             // under mu
  std::vector<std::string> annotations;         // under mu: notes for the episode, taken by the next tick
  // Finishing waits for the last commit (or a database that is away): never on the tick thread.
  struct Finisher {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::vector<Finisher> finishers;              // tick thread; the finished ones joined as new ones come
  bool recorder_active = false;                 // under mu: an episode is being recorded
  void FinishRecording() {
    const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    std::erase_if(finishers, [](Finisher& f) {
      if (!f.done->load()) return false;
      f.thread.join();
      return true;
    });
    auto done = std::make_shared<std::atomic<bool>>(false);
    finishers.push_back({std::thread([r = std::move(recorder), now, done] {
                           if (Status s = r->Finish(now); !s.ok()) {
                             std::fprintf(stderr, "deimos serve: recording: %s\n", s.error().message.c_str());
                           }
                           *done = true;
                         }),
                         done});
    stats.recording = 0;
    ++stats.episodes_recorded;
  }
  // The recorded episodes, for replay: /api/episodes, /api/episodes/N (metadata and events),
  // /api/episodes/N/frames?from=A&to=B (columns). Each request opens the store for itself.
  struct EpisodeApi {
    http::status status;
    std::string body;
  };
  EpisodeApi Episodes(const std::string& path, std::string_view target) {
    auto fail = [](http::status st, const std::string& m) { return EpisodeApi{st, ErrorJson(m)}; };
    if (options.record_db.empty()) return fail(http::status::not_found, "episodes: this server keeps none (--no-record)");
    if (!record::IsDatabaseUrl(options.record_db) && !fs::exists(options.record_db)) {
      return {http::status::ok, path == "/api/episodes" ? "[]" : ErrorJson("episodes: none recorded yet")};
    }
    auto store = record::OpenStore(options.record_db);
    if (!store.ok()) return fail(http::status::service_unavailable, store.error().message);
    auto info_json = [](const record::EpisodeInfo& e) {
      return nlohmann::json{{"id", e.id}, {"task", e.task}, {"robot", e.robot}, {"world", e.world}, {"rate", e.rate},
                            {"started", e.started}, {"ended", e.ended}, {"complete", e.complete}, {"frames", e.frames},
                            {"events", e.events}, {"dofs", e.dofs}, {"objects", e.objects}, {"arms", e.arms},
                            {"furniture_dofs", e.furniture_dofs}};
    };
    if (path == "/api/episodes") {
      auto list = (*store)->List();
      if (!list.ok()) return fail(http::status::internal_server_error, list.error().message);
      nlohmann::json out = nlohmann::json::array();
      for (const auto& e : *list) out.push_back(info_json(e));
      return {http::status::ok, out.dump()};
    }
    const std::string rest = path.substr(std::string("/api/episodes/").size());
    const size_t slash = rest.find('/');
    const std::string id_text = rest.substr(0, slash);
    const std::string what = slash == std::string::npos ? "" : rest.substr(slash + 1);
    char* end = nullptr;
    const long long id = std::strtoll(id_text.c_str(), &end, 10);
    if (id_text.empty() || *end != 0) return fail(http::status::bad_request, "episode: expected a number, got \"" + id_text.substr(0, 40) + "\"");
    auto info = (*store)->Get(id);
    if (!info.ok()) return fail(http::status::not_found, info.error().message);
    if (what.empty()) {
      auto events = (*store)->Events(id);
      if (!events.ok()) return fail(http::status::internal_server_error, events.error().message);
      nlohmann::json j = info_json(*info);
      nlohmann::json ev = nlohmann::json::array();
      for (const auto& e : *events) ev.push_back({{"t", e.t}, {"kind", e.kind}, {"subject", e.subject}, {"other", e.other}, {"value", e.value}});
      j["event_list"] = std::move(ev);
      // Its pick-and-places, segmented from the events and frames, as `episodes show` gives them.
      auto found = record::ReadPickAndPlaces(**store, *info, *events);
      if (!found.ok()) return fail(http::status::internal_server_error, found.error().message);
      nlohmann::json picks = nlohmann::json::array();
      for (const auto& p : *found) picks.push_back(record::PickAndPlaceJson(p));
      j["pick_and_places"] = std::move(picks);
      return {http::status::ok, j.dump()};
    }
    if (what != "frames") return fail(http::status::not_found, "episode " + id_text + ": no \"" + what.substr(0, 40) + "\" (frames?)");
    auto number = [&](const char* key, long long fallback) {
      const std::string v(Query(target, key));
      return v.empty() ? fallback : std::strtoll(v.c_str(), nullptr, 10);
    };
    // Paged: at most `limit` frames (20,000 at the most) from tick `from`; the next page starts
    // after the last tick returned (ticks count from the server's start, not the episode's).
    const long long from = number("from", 0), to = number("to", INT64_MAX);
    const long long limit = std::clamp<long long>(number("limit", 5000), 1, 20000);
    auto frames = (*store)->Frames(id, from, to, limit);
    if (!frames.ok()) return fail(http::status::internal_server_error, frames.error().message);
    // Columns, so that plots take them as they are.
    nlohmann::json tick = nlohmann::json::array(), t = nlohmann::json::array(), base = nlohmann::json::array(),
                   q = nlohmann::json::array(), objects = nlohmann::json::array(), furniture = nlohmann::json::array(),
                   arms = nlohmann::json::array();
    for (const auto& f : *frames) {
      tick.push_back(f.tick);
      t.push_back(f.t);
      base.push_back(f.base);
      q.push_back(f.q);
      objects.push_back(f.objects);
      furniture.push_back(f.furniture_q);
      nlohmann::json a = nlohmann::json::array();
      for (const auto& arm : f.arms) {
        a.push_back({{"attached", arm.attached}, {"error", arm.error}, {"target", arm.target}, {"gripper", arm.gripper},
                     {"holding", arm.holding}});
      }
      arms.push_back(std::move(a));
    }
    nlohmann::json j = {{"episode", id}, {"from", from}, {"limit", limit}, {"tick", tick}, {"t", t}, {"base", base}, {"q", q},
                        {"objects", objects}, {"furniture_q", furniture}, {"arms", arms}};
    if (Query(target, "links") == "1") {
      // Every link's world pose, by forward kinematics of the served robot (it must be the
      // episode's: the same DOFs and links).
      const model::RobotModel& robot = session->mapping().robot();
      std::vector<std::string> names;
      for (const model::Link& l : robot.links()) names.push_back(l.name);
      if (names != info->links || static_cast<size_t>(robot.num_dofs()) != info->dofs.size()) {
        return fail(http::status::conflict, "links: episode " + id_text + " was recorded with another robot than this server serves");
      }
      kinematics::KinematicsData fk(robot);
      nlohmann::json links = nlohmann::json::array();
      for (const auto& f : *frames) {
        const auto& b = f.base;
        kinematics::ForwardKinematics(robot, fk, f.q, MakeTransform(Eigen::Vector3d(b[0], b[1], b[2]), b[3], b[4], b[5], b[6]));
        nlohmann::json poses = nlohmann::json::array();
        for (int l = 0; l < robot.num_links(); ++l) {
          const RigidTransform& X = fk.X_WL(l);
          const Eigen::Vector4d qv = QuaternionXyzw(X);
          poses.push_back({X.translation().x(), X.translation().y(), X.translation().z(), qv[0], qv[1], qv[2], qv[3]});
        }
        links.push_back(std::move(poses));
      }
      j["link_names"] = names;
      j["links"] = std::move(links);
    }
    return {http::status::ok, j.dump()};
  }

  // A POST body as the WebSocket message of `type` it stands for, checked the same way.
  static Result<ClientMessage> PostedMessage(const std::string& text, const char* type, const char* shape) {
    nlohmann::json body = nlohmann::json::parse(text, nullptr, false);
    if (!body.is_object()) return InvalidInput(std::string("body: expected a JSON object ") + shape);
    body["type"] = type;
    return ParseClientMessage(body.dump());
  }

  // Under mu: from the operator's `recording` message or POST /api/recording.
  void SetRecording(bool on, const std::string& label) {
    if (!label.empty()) task = label;
    stats.record = on && !options.record_db.empty();
  }
  std::string RecordingJson() {
    std::lock_guard lock(mu);
    nlohmann::json j = {{"available", !options.record_db.empty()},
                        {"record", stats.record.load()},
                        {"episode", stats.recording.load() > 0 ? nlohmann::json(stats.recording.load()) : nlohmann::json()},
                        {"task", task},
                        {"episodes_recorded", stats.episodes_recorded.load()},
                        {"db", record::Redacted(options.record_db)}};
    return j.dump();
  }
  void StartRecording() {
    record::RecorderOptions o;
    o.spill = options.spill_dir / ("deimos-spill-" + std::to_string(std::time(nullptr)) + ".db");
    o.warn = [](const std::string& m) { std::fprintf(stderr, "deimos serve: recording: %s\n", m.c_str()); };
    std::string label;
    {
      std::lock_guard lock(mu);
      label = task;
    }
    recorder = record::Recorder::Open(options.record_db, EpisodeInfoOf(*session, label, options.software), std::move(o));
  }
  void Broadcast(std::shared_ptr<const std::string> message);
  // HTTP: the response for one request.
  http::response<http::string_body> Handle(http::request<http::string_body>&& req);
  bool Authorized(std::string_view target) const {
    return options.token.empty() || Query(target, "token") == options.token;
  }
};

namespace {

// One WebSocket client: an operator or a spectator. Writes are queued; a state waiting to be
// written is replaced by a newer one, so a slow client gets fewer states, never a growing queue.
template <class Stream>
class WsConnection : public Client, public std::enable_shared_from_this<WsConnection<Stream>> {
 public:
  WsConnection(Stream&& stream, Server::Impl& server, bool is_operator)
      : ws_(std::move(stream)), server_(server), operator_(is_operator) {}
  using std::enable_shared_from_this<WsConnection<Stream>>::shared_from_this;

  bool is_operator() const { return operator_; }

  void Accept(http::request<http::string_body> req, std::string first_message, bool refuse) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    // Up to 1 MB is read and answered with an error (ParseClientMessage refuses more than
    // kMaxClientMessage); beyond that the connection is closed.
    ws_.read_message_max(1 << 20);
    ws_.async_accept(req, [self = shared_from_this(), first = std::move(first_message), refuse](beast::error_code ec) {
      if (ec) return;
      // Nothing may be written before the handshake is done: what came meanwhile waits behind
      // the first message.
      self->open_ = true;
      self->queue_.push_front(std::make_shared<const std::string>(first));
      if (refuse) self->closing_ = true;  // close after the message
      self->Write();
      if (!refuse) self->Read();
    });
  }

  // From the network thread only.
  void Queue(std::shared_ptr<const std::string> message, bool is_state) override {
    if (!open_ || closing_) {  // not yet accepted (or being refused): keep only the latest state
      if (is_state) {
        pending_state_ = std::move(message);
      } else if (!closing_) {
        queue_.push_back(std::move(message));
      }
      return;
    }
    if (is_state) {
      if (writing_) {
        pending_state_ = std::move(message);
        return;
      }
    }
    queue_.push_back(std::move(message));
    if (!writing_) Write();
  }

  void Close() override {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

 private:
  void Write() {
    if (queue_.empty() && pending_state_) {
      queue_.push_back(std::move(pending_state_));
      pending_state_.reset();
    }
    if (queue_.empty()) {
      writing_ = false;
      if (closing_) {
        ws_.async_close(websocket::close_reason(websocket::close_code::policy_error, "an operator is already connected"),
                        [self = shared_from_this()](beast::error_code) {});
      }
      return;
    }
    writing_ = true;
    auto message = queue_.front();
    queue_.pop_front();
    ws_.text(true);
    ws_.async_write(net::buffer(*message), [self = shared_from_this(), message](beast::error_code ec, size_t bytes) {
      if (ec) {
        self->writing_ = false;
        return;
      }
      self->server_.stats.bytes_sent += bytes;
      self->Write();
    });
  }

  void Read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t) {
      if (ec) {
        self->Gone();
        return;
      }
      const std::string text = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(self->buffer_.size());
      self->OnMessage(text);
      self->Read();
    });
  }

  void OnMessage(const std::string& text) {
    auto message = ParseClientMessage(text);
    if (!message.ok()) {
      ++server_.stats.rejected;
      Queue(std::make_shared<const std::string>(ErrorJson(message.error().message)), false);
      return;
    }
    if (message->type == ClientMessage::Type::kPing) {
      char pong[96];
      std::snprintf(pong, sizeof pong, "{\"type\":\"pong\",\"t\":%.6f}", message->client_time);
      Queue(std::make_shared<const std::string>(pong), false);
      return;
    }
    if (message->type == ClientMessage::Type::kAnnotate) {  // anyone watching may note something
      std::lock_guard lock(server_.mu);
      if (!server_.recorder_active) {  // said, not dropped in silence
        const std::string error = ErrorJson("annotate: no episode is being recorded, the note is not kept");
        Queue(std::make_shared<const std::string>(error), false);
        return;
      }
      server_.annotations.push_back(message->text);
      return;
    }
    if (!operator_) {
      ++server_.stats.rejected;
      Queue(std::make_shared<const std::string>(ErrorJson("type: a spectator cannot drive the robot")), false);
      return;
    }
    std::lock_guard lock(server_.mu);
    if (message->type == ClientMessage::Type::kResetWorld) {
      server_.reset_requested = true;
      return;
    }
    if (message->type == ClientMessage::Type::kRecording) {
      server_.SetRecording(message->record, message->task);
      return;
    }
    server_.latest = std::move(message).value();
    server_.have_input = true;
    ++server_.stats.inputs;
  }

  void Gone() {
    std::lock_guard lock(server_.mu);
    if (operator_) {
      --server_.stats.operators;
      server_.have_input = false;  // the robot freezes until an operator sends again
    } else {
      --server_.stats.spectators;
    }
  }

  websocket::stream<Stream> ws_;
  Server::Impl& server_;
  bool operator_;
  beast::flat_buffer buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  std::shared_ptr<const std::string> pending_state_;
  bool writing_ = false;
  bool closing_ = false;
  bool open_ = false;  // the WebSocket handshake is done
};

// One HTTP connection: requests until it upgrades to a WebSocket or closes.
template <class Stream>
class HttpConnection : public std::enable_shared_from_this<HttpConnection<Stream>> {
 public:
  HttpConnection(Stream&& stream, Server::Impl& server) : stream_(std::move(stream)), server_(server) {}
  using std::enable_shared_from_this<HttpConnection<Stream>>::shared_from_this;

  // TLS first, when the stream has it.
  void Start() {
    if constexpr (std::is_same_v<Stream, beast::tcp_stream>) {
      Read();
    } else {
      beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(30));
      stream_.async_handshake(net::ssl::stream_base::server, [self = shared_from_this()](beast::error_code ec) {
        if (!ec) self->Read();
      });
    }
  }

  void Read() {
    parser_.emplace();
    parser_->body_limit(64 * 1024);
    beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return;
      self->OnRequest(self->parser_->release());
    });
  }

 private:
  void OnRequest(http::request<http::string_body> req) {
    if (websocket::is_upgrade(req) && PathOf(std::string_view(req.target().data(), req.target().size())) == "/ws") {
      Upgrade(std::move(req));
      return;
    }
    const bool keep = req.keep_alive();
    auto res = std::make_shared<http::response<http::string_body>>(server_.Handle(std::move(req)));
    http::async_write(stream_, *res,
                       [self = shared_from_this(), keep, res](beast::error_code ec, size_t bytes) {
                         self->server_.stats.bytes_sent += bytes;
                         if (ec || !keep) {
                           beast::error_code ignored;
                           beast::get_lowest_layer(self->stream_).socket().shutdown(tcp::socket::shutdown_send, ignored);
                           return;
                         }
                         self->Read();
                       });
  }

  void Upgrade(http::request<http::string_body> req) {
    const std::string target(req.target());
    beast::get_lowest_layer(stream_).expires_never();
    const std::string role = Query(target, "role").empty() ? "spectator" : Query(target, "role");
    if (!server_.Authorized(target) || (role != "operator" && role != "spectator")) {
      ++server_.stats.rejected;
      http::response<http::string_body> res{http::status::forbidden, req.version()};
      res.set(http::field::content_type, "text/plain");
      res.body() = !server_.Authorized(target) ? "a token is needed: /ws?token=...\n" : "role must be operator or spectator\n";
      res.prepare_payload();
      auto message = std::make_shared<http::response<http::string_body>>(std::move(res));
      http::async_write(stream_, *message, [self = shared_from_this(), message](beast::error_code, size_t) {});
      return;
    }
    std::lock_guard lock(server_.mu);
    const bool is_operator = role == "operator";
    bool refuse = false;
    if (is_operator && !server_.operator_connection.expired()) refuse = true;
    auto ws = std::make_shared<WsConnection<Stream>>(std::move(stream_), server_, is_operator && !refuse);
    std::string first;
    if (refuse) {
      ++server_.stats.rejected;
      first = ErrorJson("role: an operator is already connected; join as a spectator (/ws?role=spectator)");
    } else {
      first = is_operator ? server_.welcome_operator : server_.welcome_spectator;
      server_.clients.push_back(ws);
      if (is_operator) {
        server_.operator_connection = ws;
        server_.have_input = false;
        ++server_.stats.operators;
      } else {
        ++server_.stats.spectators;
      }
    }
    ws->Accept(std::move(req), std::move(first), refuse);
  }

  Stream stream_;
  Server::Impl& server_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace

http::response<http::string_body> Server::Impl::Handle(http::request<http::string_body>&& req) {
  const std::string target(req.target());
  const std::string path(PathOf(target));
  auto respond = [&](http::status status, std::string_view type, std::string body) {
    http::response<http::string_body> res{status, req.version()};
    res.set(http::field::server, "deimos");
    res.set(http::field::content_type, std::string(type));
    res.set(http::field::cache_control, "no-cache");
    res.keep_alive(req.keep_alive());
    res.body() = std::move(body);
    res.prepare_payload();
    return res;
  };
  if (path == "/api/annotation" && req.method() == http::verb::post) {
    if (!Authorized(target)) return respond(http::status::forbidden, "text/plain", "a token is needed: ?token=...\n");
    auto m = PostedMessage(req.body(), "annotate", "{\"text\": ...}");
    if (!m.ok()) return respond(http::status::bad_request, "application/json", ErrorJson(m.error().message));
    std::lock_guard lock(mu);
    if (!recorder_active) return respond(http::status::conflict, "application/json", ErrorJson("annotation: no episode is being recorded"));
    annotations.push_back(m->text);
    return respond(http::status::ok, "application/json", nlohmann::json{{"episode", stats.recording.load()}}.dump());
  }
  if (path == "/api/recording" && req.method() == http::verb::post) {
    if (!Authorized(target)) return respond(http::status::forbidden, "text/plain", "a token is needed: ?token=...\n");
    auto m = PostedMessage(req.body(), "recording", "{\"record\": true|false, \"task\": ...}");
    if (!m.ok()) return respond(http::status::bad_request, "application/json", ErrorJson(m.error().message));
    if (options.record_db.empty() && m->record) {
      return respond(http::status::conflict, "application/json", ErrorJson("record: this server was started with --no-record"));
    }
    {
      std::lock_guard lock(mu);
      SetRecording(m->record, m->task);
    }
    return respond(http::status::ok, "application/json", RecordingJson());
  }
  if (req.method() != http::verb::get && req.method() != http::verb::head) {
    return respond(http::status::method_not_allowed, "text/plain", "only GET (and POST /api/recording, /api/annotation)\n");
  }
  if (auto it = assets.find(path); it != assets.end()) return respond(http::status::ok, "model/gltf-binary", it->second);
  if (path.rfind("/api/", 0) == 0) {
    if (!Authorized(target)) return respond(http::status::forbidden, "text/plain", "a token is needed: ?token=...\n");
    if (path == "/api/recording") return respond(http::status::ok, "application/json", RecordingJson());
    if (path == "/api/episodes" || path.rfind("/api/episodes/", 0) == 0) {
      const EpisodeApi r = Episodes(path, target);
      return respond(r.status, "application/json", r.body);
    }
    if (path == "/api/session") {
      nlohmann::json j = {{"protocol", kProtocolVersion},
                          {"rate", session->rate()},
                          {"ticks", stats.ticks.load()},
                          {"operator", stats.operators.load() > 0},
                          {"spectators", stats.spectators.load()},
                          {"inputs", stats.inputs.load()},
                          {"rejected", stats.rejected.load()},
                          {"recording", stats.recording.load() > 0 ? nlohmann::json(stats.recording.load()) : nlohmann::json()},
                          {"episodes_recorded", stats.episodes_recorded.load()},
                          {"last_tick_ms", stats.last_tick_ms.load()}};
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

void Server::Impl::Accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (running) Accept();
      return;
    }
    if (tls) {
      using TlsStream = beast::ssl_stream<beast::tcp_stream>;
      std::make_shared<HttpConnection<TlsStream>>(TlsStream(beast::tcp_stream(std::move(socket)), *tls), *this)->Start();
    } else {
      std::make_shared<HttpConnection<beast::tcp_stream>>(beast::tcp_stream(std::move(socket)), *this)->Start();
    }
    Accept();
  });
}

void Server::Impl::Broadcast(std::shared_ptr<const std::string> message) {
  net::post(ioc, [this, message] {
    std::lock_guard lock(mu);
    for (auto it = clients.begin(); it != clients.end();) {
      if (auto c = it->lock()) {
        c->Queue(message, true);
        ++it;
      } else {
        it = clients.erase(it);
      }
    }
  });
}

void Server::Impl::TickLoop() {
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / session->rate()));
  auto next = Clock::now();
  std::uint64_t tick = 0, input_seq = 0;
  std::string state;
  state.reserve(4096);
  {
    std::lock_guard lock(times_mu);
    tick_ms.reserve(kTickTimes);
  }
  embody::OperatorInput input;
  while (running) {
    next += period;
    std::this_thread::sleep_until(next);
    if (Clock::now() - next > 10 * period) next = Clock::now();  // fell far behind (debugger, suspend): do not race
    bool drive = false, reset = false, op = false;
    {
      std::lock_guard lock(mu);
      op = !operator_connection.expired();
      drive = op && have_input;
      if (drive) {
        input = latest.input;
        input_seq = latest.seq;
      }
      reset = reset_requested;
      reset_requested = false;
    }
    const auto t0 = Clock::now();
    // An episode per operator session: from the first input to the disconnect (or until
    // recording is switched off). The store is opened by the recorder's own thread.
    if (!options.record_db.empty()) {
      const bool want = drive && stats.record.load();
      if (want && !recorder) {
        StartRecording();
      } else if (!want && recorder) {
        FinishRecording();
      }
    }
    const char* recording_state = nullptr;
    if (recorder) {
      const record::RecorderStatus rs = recorder->status();
      stats.recording = rs.episode;
      recording_state = rs.state == record::RecorderStatus::State::kRecording   ? (rs.episode > 0 ? "recording" : "starting")
                        : rs.state == record::RecorderStatus::State::kBuffering ? "buffering"
                                                                                : "spilled";
    } else if (!options.record_db.empty()) {
      recording_state = stats.record.load() ? "ready" : "paused";  // what a switch in the client shows
    }
    if (reset) {
      if (recorder) FinishRecording();  // a new world, a new episode (the tick count starts again)
      session->Reset();
    }
    // The session's clock, not the client's, times the mapping.
    input.time = static_cast<double>(tick + 1) / session->rate();
    if (drive) {
      session->Tick(input);
    } else {
      session->Hold();  // no operator (or none sent yet): the robot stays, the world goes on
    }
    ++tick;
    std::vector<std::string> notes;
    {
      std::lock_guard lock(mu);
      notes.swap(annotations);
      recorder_active = recorder != nullptr;
    }
    if (recorder && drive) {
      std::vector<record::EventRecord> events = EventsOf(*session);
      for (std::string& note : notes) {
        const double t = session->world().time();
        events.push_back({t, "annotation", note, "", 0, nlohmann::json{{"time", t}, {"event", "annotation"}, {"text", note}}.dump()});
      }
      recorder->Add(FrameOf(*session, input), std::move(events));
    }
    StateJson(*session, tick, input_seq, op, state, recorder ? stats.recording.load() : 0, recording_state);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    stats.last_tick_ms = ms;
    {
      std::lock_guard lock(times_mu);
      if (tick_ms.size() < kTickTimes) {
        tick_ms.push_back(ms);
      } else {
        tick_ms[tick % kTickTimes] = ms;
      }
    }
    stats.ticks = tick;
    Broadcast(std::make_shared<const std::string>(state));
  }
}

Result<std::unique_ptr<Server>> Server::Create(std::unique_ptr<Session> session, ServerOptions options) {
  const bool tls = options.tls_self_signed || !options.tls_cert.empty();
  if (!IsLoopback(options.bind) && (!tls || options.token.empty())) {
    return InvalidInput("--bind " + options.bind +
                        ": serving beyond this machine needs TLS (--tls-cert/--tls-key or --tls-self-signed) and a "
                        "--token (WebXR needs a secure context except on localhost); or serve on 127.0.0.1 and reach it "
                        "from a Quest over USB with `adb reverse tcp:" + std::to_string(options.port) + " tcp:" +
                        std::to_string(options.port) + "` (see README)");
  }
  if (options.tls_cert.empty() != options.tls_key.empty()) return InvalidInput("--tls-cert and --tls-key go together");
  auto server = std::unique_ptr<Server>(new Server());
  auto impl = std::make_unique<Impl>();
  if (tls) {
    impl->tls.emplace(net::ssl::context::tls_server);
    net::ssl::context& ctx = *impl->tls;
    ctx.set_options(net::ssl::context::default_workarounds | net::ssl::context::no_sslv2 | net::ssl::context::no_sslv3 |
                    net::ssl::context::no_tlsv1 | net::ssl::context::no_tlsv1_1);
    boost::system::error_code ec;
    if (options.tls_self_signed) {
      std::vector<std::string> hosts = {"localhost", "127.0.0.1"};
      if (!IsLoopback(options.bind) && options.bind != "0.0.0.0" && options.bind != "::") hosts.push_back(options.bind);
      auto cert = MakeSelfSignedCertificate(hosts);
      if (!cert.ok()) return cert.error();
      ctx.use_certificate_chain(net::buffer(cert->cert_pem), ec);
      if (!ec) ctx.use_private_key(net::buffer(cert->key_pem), net::ssl::context::pem, ec);
      impl->tls_fingerprint = cert->fingerprint;
    } else {
      ctx.use_certificate_chain_file(options.tls_cert.string(), ec);
      if (ec) return InvalidInput("--tls-cert " + options.tls_cert.string() + ": " + ec.message());
      ctx.use_private_key_file(options.tls_key.string(), net::ssl::context::pem, ec);
      if (ec) return InvalidInput("--tls-key " + options.tls_key.string() + ": " + ec.message());
    }
    if (ec) return Error{ErrorCode::kIo, "TLS: " + ec.message()};
  }
  impl->options = options;
  impl->task = options.task;
  impl->stats.record = options.record && !options.record_db.empty();
  impl->session = std::move(session);
  Session& s = *impl->session;
  // The assets, once.
  Diagnostics d;
  auto robot_glb = rig::ExportGlb(s.mapping().robot(), {}, d);
  if (!robot_glb.ok()) return robot_glb.error();
  impl->assets["/robot.glb"] = std::move(robot_glb).value();
  const sim::WorldModel& world = s.sim_model().world();
  auto world_glb = rig::ExportGlb(*world.furniture, {}, d);
  if (!world_glb.ok()) return world_glb.error();
  impl->assets["/world.glb"] = std::move(world_glb).value();
  for (const sim::WorldObject& o : world.objects) {
    auto glb = rig::ExportGlb(*o.model, {}, d);
    if (!glb.ok()) return glb.error();
    impl->assets["/objects/" + o.name + ".glb"] = std::move(glb).value();
  }
  impl->welcome_operator = WelcomeJson(s, "operator");
  impl->welcome_spectator = WelcomeJson(s, "spectator");
  // Bind now, so a port in use is an error here.
  boost::system::error_code ec;
  const auto address = net::ip::make_address(options.bind == "localhost" ? "127.0.0.1" : options.bind, ec);
  if (ec) return InvalidInput("--bind " + options.bind + ": not an IP address");
  const tcp::endpoint endpoint(address, options.port);
  impl->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl->acceptor.bind(endpoint, ec);
  if (!ec) impl->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) return Error{ErrorCode::kIo, options.bind + ":" + std::to_string(options.port) + ": " + ec.message()};
  server->impl_ = std::move(impl);
  return server;
}

void Server::Start() {
  Impl& s = *impl_;
  s.running = true;
  s.Accept();
  s.io_thread = std::thread([&s] { s.ioc.run(); });
  s.tick_thread = std::thread([&s] { s.TickLoop(); });
}

void Server::Stop() {
  if (!impl_ || impl_->stopped.exchange(true)) return;
  Impl& s = *impl_;
  s.running = false;
  if (s.tick_thread.joinable()) s.tick_thread.join();
  if (s.recorder) s.FinishRecording();
  for (Impl::Finisher& f : s.finishers) f.thread.join();
  net::post(s.ioc, [&s] {
    boost::system::error_code ec;
    s.acceptor.close(ec);
    std::lock_guard lock(s.mu);
    for (auto& w : s.clients) {
      if (auto c = w.lock()) c->Close();
    }
  });
  // Let the closes run, then stop.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  s.ioc.stop();
  if (s.io_thread.joinable()) s.io_thread.join();
}

void Server::Wait() {
  while (!stop_requested_ && !impl_->stopped) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  Stop();
}

Server::~Server() { Stop(); }

unsigned short Server::port() const {
  boost::system::error_code ec;
  return impl_->acceptor.local_endpoint(ec).port();
}

const ServerStats& Server::stats() const { return impl_->stats; }
bool Server::tls() const { return impl_->tls.has_value(); }
const std::string& Server::tls_fingerprint() const { return impl_->tls_fingerprint; }

std::vector<double> Server::TickTimes() const {
  std::lock_guard lock(impl_->times_mu);
  return impl_->tick_ms;
}

}  // namespace deimos::server
