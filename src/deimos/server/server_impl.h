#pragma once
/// @file
/// What the parts of `deimos serve` share (internal to the server module): the Server's state,
/// the HTTP routes (routes.cc), TLS (tls.cc), the connections (connection.h), the room that
/// ticks the session (room.h). Includes Boost.Beast: never include it outside server/.

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/http.hpp>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "deimos/server/http_server.h"
#include "deimos/server/room.h"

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

/// True for the requests that may take long (the episodes API: the store, big replies): they
/// run on Server::Impl::workers, never on the network thread.
inline bool IsSlowRequest(std::string_view path) { return path == "/api/episodes" || path.rfind("/api/episodes/", 0) == 0; }

}  // namespace internal

struct Server::Impl {
  ServerOptions options;
  ServerStats stats;
  std::unique_ptr<internal::Room> room;
  std::map<std::string, std::string> assets;  // path -> glb bytes
  std::string welcome_operator, welcome_spectator;

  boost::asio::io_context ioc{1};
  boost::asio::ip::tcp::acceptor acceptor{ioc};
  std::thread io_thread;
  boost::asio::thread_pool workers{1};  // the slow requests (IsSlowRequest)
  std::atomic<bool> running{false};
  std::atomic<bool> stopped{false};
  std::unique_ptr<boost::asio::ssl::context> tls;  // with --tls-*
  std::string tls_fingerprint;

  std::mutex mu;  // the connections, from the network thread and Broadcast
  std::vector<std::weak_ptr<internal::Client>> clients;
  std::weak_ptr<internal::Client> operator_connection;

  void Accept();
  void Broadcast(std::shared_ptr<const std::string> message);
  /// The response to one HTTP request; any failure is a 4xx/5xx response naming it, never a
  /// throw. Safe on any thread (reads only what does not change after Create()).
  boost::beast::http::response<boost::beast::http::string_body> Handle(
      const boost::beast::http::request<boost::beast::http::string_body>& req);
  /// What a request's `?token=` lets it do: watch (the spectator token or the operator's) or
  /// drive (the operator's). Without --token anyone may do either.
  enum class Access { kWatch, kDrive };
  bool Authorized(std::string_view target, Access access) const;

 private:
  boost::beast::http::response<boost::beast::http::string_body> Route(
      const boost::beast::http::request<boost::beast::http::string_body>& req);
};

}  // namespace deimos::server
