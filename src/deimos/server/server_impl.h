#pragma once
/// @file
/// What the parts of `deimos serve` share (internal to the server module): the Server's state
/// and its rooms (rooms.cc), the HTTP routes (routes.cc), TLS (tls.cc), the connections
/// (connection.cc), the room that ticks a session (room.h) on the worker threads (tick_pool.h).
/// Includes Boost.Beast: never include it outside server/.

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "deimos/server/http_server.h"
#include "deimos/server/room.h"
#include "deimos/server/tick_pool.h"

namespace deimos::server {

namespace internal {

/// What the network thread broadcasts to: a WebSocket client over plain TCP or TLS.
class Client {
 public:
  virtual ~Client() = default;
  virtual void Queue(std::shared_ptr<const std::string> message, bool is_state) = 0;
  virtual void Close() = 0;
};

/// The server's TLS context from its options (a self-signed certificate or the given files);
/// `fingerprint` gets a self-signed certificate's SHA-256. Errors name the file that failed.
Result<std::unique_ptr<boost::asio::ssl::context>> MakeTlsContext(const ServerOptions& options, std::string& fingerprint);

/// The path of a request target (without its query).
inline std::string_view PathOf(std::string_view target) { return target.substr(0, target.find('?')); }

/// True for the requests that may take long (the episodes API and the leaderboard: the store,
/// big replies; the rooms API: making or closing a room): they run on Server::Impl::workers,
/// never on the network thread.
inline bool IsSlowRequest(std::string_view path) {
  return path == "/api/episodes" || path.rfind("/api/episodes/", 0) == 0 || path == "/api/leaderboard" || path == "/api/rooms" ||
         path.rfind("/api/rooms/", 0) == 0;
}

/// The glb files of a room's robot, furniture and objects, by URL path.
using Assets = std::map<std::string, std::string>;

/// What a request's token lets it do in a room (or, for `room` null, with the server).
enum class Access {
  kNone,
  kRead,   ///< see: the state, the assets, the API (on a server without --token, anyone)
  kWatch,  ///< and note: annotations (a spectator's token)
  kDrive,  ///< and drive, reset, switch recording, close the room (an operator's token)
};

/// One room as the server keeps it: its session ticking (Room), its clients, its assets, its tokens.
struct RoomEntry {
  std::string id;         ///< "main" for the room the server was made with
  ServerOptions options;  ///< the server's, with this room's task card and label
  ServerStats stats;
  std::unique_ptr<Room> room;
  std::shared_ptr<const Assets> assets;
  std::string welcome_operator, welcome_spectator;
  /// A made room's own (random); the main room has none: the server's --token and
  /// --spectator-token are its.
  std::string operator_token, spectator_token;
  std::string robot, world;
  double created = 0;  ///< Unix time, s
  // Under Server::Impl::mu.
  std::vector<std::weak_ptr<Client>> clients;
  std::weak_ptr<Client> operator_connection;
  std::chrono::steady_clock::time_point idle_since = std::chrono::steady_clock::now();  // nobody in it since
  bool closed = false;
};

}  // namespace internal

struct Server::Impl {
  ServerOptions options;
  std::unique_ptr<internal::TickPool> pool;  // before the rooms: it outlives them
  std::shared_ptr<internal::RoomEntry> main;  // the room the server was made with (never closed)

  boost::asio::io_context ioc{1};
  boost::asio::ip::tcp::acceptor acceptor{ioc};
  boost::asio::steady_timer reaper{ioc};  // closes the rooms left empty (Reap)
  std::thread io_thread;
  boost::asio::thread_pool workers{2};  // the slow requests (IsSlowRequest)
  std::atomic<bool> running{false};
  std::atomic<bool> stopped{false};
  std::unique_ptr<boost::asio::ssl::context> tls;  // with --tls-*
  std::string tls_fingerprint;

  std::mutex mu;  // the rooms and their connections, from the network thread, the workers and Broadcast
  std::map<std::string, std::shared_ptr<internal::RoomEntry>> rooms;
  int rooms_made = 0;  // the ids of made rooms count up
  int rooms_starting = 0;  // being made on a worker (they count against --max-rooms)

  std::mutex assets_mu;  // the assets of each robot and world, made once
  std::map<std::string, std::shared_ptr<const internal::Assets>> assets;

  void Accept();
  /// A room's tick state to its clients.
  void Broadcast(const std::weak_ptr<internal::RoomEntry>& room, std::shared_ptr<const std::string> message);
  /// The response to one HTTP request; any failure is a 4xx/5xx response naming it, never a
  /// throw. Safe on any thread.
  boost::beast::http::response<boost::beast::http::string_body> Handle(
      const boost::beast::http::request<boost::beast::http::string_body>& req);
  /// What a request's `?token=` lets it do in `room` (null: with the server: its lists, the
  /// store, making rooms).
  internal::Access AccessOf(const internal::RoomEntry* room, std::string_view target) const;
  /// The room a request target names (`?room=ID`; none: the main room), or null.
  std::shared_ptr<internal::RoomEntry> RoomOf(std::string_view target);

  /// A room for `session` (its assets made, or taken from another room of the same robot and
  /// world), not yet ticking; `id` empty: the next made room's.
  Result<std::shared_ptr<internal::RoomEntry>> MakeRoom(std::unique_ptr<session::Session> session, session::TaskCard task,
                                                        const std::string& robot, const std::string& world, Diagnostics& d);
  /// Starts a made room ticking and lists it.
  void OpenRoom(const std::shared_ptr<internal::RoomEntry>& room);
  /// Unlists a room, closes its connections and stops it (on a worker: its last episode's
  /// commit is waited for there). Never the main room.
  void CloseRoom(const std::shared_ptr<internal::RoomEntry>& room);
  /// Every second: closes the made rooms nobody has been in for ServerOptions::room_idle_close.
  void Reap();
  /// GET /api/rooms.
  std::string RoomsJson();
  /// One room as GET /api/rooms lists it; under mu.
  nlohmann::json RoomJson(const internal::RoomEntry& room) const;

 private:
  boost::beast::http::response<boost::beast::http::string_body> Route(
      const boost::beast::http::request<boost::beast::http::string_body>& req);
  /// /api/rooms (GET: the list and the catalog; POST: a new room) and /api/rooms/ID (GET, DELETE).
  boost::beast::http::response<boost::beast::http::string_body> RoomsRoute(
      const boost::beast::http::request<boost::beast::http::string_body>& req, const std::string& target, const std::string& path);
};

}  // namespace deimos::server
