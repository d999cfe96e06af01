#include "deimos/server/http_server.h"

#include <boost/asio/post.hpp>
#include <chrono>

#include "deimos/server/protocol.h"
#include "deimos/server/server_impl.h"

namespace deimos::server {

namespace net = boost::asio;
using tcp = net::ip::tcp;

Result<std::unique_ptr<Server>> Server::Create(std::unique_ptr<session::Session> session, ServerOptions options,
                                                Diagnostics& diagnostics) {
  const bool tls = options.tls_self_signed || !options.tls_cert.empty();
  if (!IsLoopback(options.bind) && (!tls || options.token.empty())) {
    return InvalidInput("--bind " + options.bind +
                        ": serving beyond this machine needs TLS (--tls-cert/--tls-key or --tls-self-signed) and a "
                        "--token (WebXR needs a secure context except on localhost); or serve on 127.0.0.1 and reach it "
                        "from a Quest over USB with `adb reverse tcp:" + std::to_string(options.port) + " tcp:" +
                        std::to_string(options.port) + "` (see README)");
  }
  if (options.tls_cert.empty() != options.tls_key.empty()) return InvalidInput("--tls-cert and --tls-key go together");
  if (!options.spectator_token.empty() && options.token.empty()) {
    return InvalidInput("--spectator-token needs --token (the operator's): without it anyone may drive");
  }
  if (!options.spectator_token.empty() && options.spectator_token == options.token) {
    return InvalidInput("--spectator-token: the same as --token; a spectator could drive");
  }
  if (options.max_spectators < 0) return InvalidInput("--max-spectators: expected 0 or more");
  auto server = std::unique_ptr<Server>(new Server());
  auto impl = std::make_unique<Impl>();
  if (tls) {
    auto ctx = internal::MakeTlsContext(options, impl->tls_fingerprint);
    if (!ctx.ok()) return ctx.error();
    impl->tls = std::move(ctx).value();
  }
  if (options.max_rooms < 1) return InvalidInput("--max-rooms: expected 1 or more (the main room is one)");
  if (!(options.room_idle_close >= 0)) return InvalidInput("--room-idle-close: expected 0 s or more");
  impl->options = options;
  impl->pool = std::make_unique<internal::TickPool>(options.tick_threads);
  const std::string robot = session->mapping().robot().name();
  std::string world = session->sim_model().world().name;
  session::TaskCard task = options.task_card;
  // The served world as the catalog has it: the lobby's name for it, its first card (the whole
  // task, in words) when none was given.
  static const std::vector<session::Catalog::World> kNone;  // no catalog: nothing to go through
  for (const session::Catalog::World& w : options.catalog ? options.catalog->worlds() : kNone) {
    if (w.model->name != world) continue;
    world = w.name;
    if (task.name.empty() && !w.tasks.empty()) task = w.tasks.front();
    break;
  }
  auto main = impl->MakeRoom(std::move(session), std::move(task), robot, world, diagnostics);
  if (!main.ok()) return main.error();
  (*main)->id = "main";
  impl->main = *main;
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
  s.Reap();
  s.OpenRoom(s.main);
  s.io_thread = std::thread([&s] { s.ioc.run(); });
}

void Server::Stop() {
  if (!impl_ || impl_->stopped.exchange(true)) return;
  Impl& s = *impl_;
  s.running = false;
  std::vector<std::shared_ptr<internal::RoomEntry>> rooms;
  {
    std::lock_guard lock(s.mu);
    for (auto& [id, room] : s.rooms) rooms.push_back(room);
  }
  for (auto& room : rooms) room->room->Stop();
  s.workers.join();  // the rooms being made or closed
  {
    std::lock_guard lock(s.mu);  // one made meanwhile
    for (auto& [id, room] : s.rooms) rooms.push_back(room);
  }
  for (auto& room : rooms) room->room->Stop();
  net::post(s.ioc, [&s] {
    boost::system::error_code ec;
    s.acceptor.close(ec);
    s.reaper.cancel();
    std::lock_guard lock(s.mu);
    for (auto& [id, room] : s.rooms) {
      for (auto& w : room->clients) {
        if (auto c = w.lock()) c->Close();
      }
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

const ServerStats& Server::stats() const { return impl_->main->stats; }
bool Server::tls() const { return impl_->tls != nullptr; }
const std::string& Server::tls_fingerprint() const { return impl_->tls_fingerprint; }

std::vector<double> Server::TickTimes() const { return impl_->main->room->TickTimes(); }

std::vector<std::string> Server::Rooms() const {
  std::vector<std::string> ids = {"main"};
  std::lock_guard lock(impl_->mu);
  for (const auto& [id, room] : impl_->rooms) {
    if (id != "main") ids.push_back(id);
  }
  return ids;
}

}  // namespace deimos::server
