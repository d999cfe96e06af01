// The connections of deimos serve: HTTP requests until an upgrade, then a WebSocket (operator
// or spectator), over plain TCP or TLS; and the acceptor that makes them.
#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cstdio>
#include <deque>
#include <optional>
#include <type_traits>

#include "deimos/server/episodes_api.h"
#include "deimos/server/protocol.h"
#include "deimos/server/server_impl.h"

namespace deimos::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace internal {
namespace {

using internal::Access;

// One WebSocket client: an operator or a spectator. Writes are queued; a state waiting to be
// written is replaced by a newer one, so a slow client gets fewer states, never a growing queue.
template <class Stream>
class WsConnection : public Client, public std::enable_shared_from_this<WsConnection<Stream>> {
 public:
  WsConnection(Stream&& stream, Server::Impl& server, std::shared_ptr<RoomEntry> room, bool is_operator, bool may_note)
      : ws_(std::move(stream)), server_(server), room_(std::move(room)), operator_(is_operator), may_note_(may_note) {}
  using std::enable_shared_from_this<WsConnection<Stream>>::shared_from_this;

  bool is_operator() const { return operator_; }

  /// `refusal` (empty: accepted): why the connection is closed after its first message.
  void Accept(http::request<http::string_body> req, std::string first_message, std::string refusal) {
    const bool refuse = !refusal.empty();
    const size_t field = refusal.find(": ");  // the reason without its "role: "
    close_reason_ = refusal.substr(field == std::string::npos ? 0 : field + 2, 120);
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
        ws_.async_close(websocket::close_reason(websocket::close_code::policy_error, close_reason_),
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
      self->room_->stats.bytes_sent += bytes;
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
      ++room_->stats.rejected;
      Queue(std::make_shared<const std::string>(ErrorJson(message.error().message)), false);
      return;
    }
    if (message->type == ClientMessage::Type::kPing) {
      char pong[96];
      std::snprintf(pong, sizeof pong, "{\"type\":\"pong\",\"t\":%.6f}", message->client_time);
      Queue(std::make_shared<const std::string>(pong), false);
      return;
    }
    if (message->type == ClientMessage::Type::kAnnotate) {  // anyone with a token of the room may note something
      if (!may_note_) {
        ++room_->stats.rejected;
        Queue(std::make_shared<const std::string>(ErrorJson("annotate: a note needs a token of this room (?token=...)")), false);
        return;
      }
      if (!room_->room->Annotate(message->text)) {  // said, not dropped in silence
        const std::string error = ErrorJson("annotate: no episode is being recorded, the note is not kept");
        Queue(std::make_shared<const std::string>(error), false);
      }
      return;
    }
    if (!operator_) {
      ++room_->stats.rejected;
      Queue(std::make_shared<const std::string>(ErrorJson("type: a spectator cannot drive the robot")), false);
      return;
    }
    if (message->type == ClientMessage::Type::kResetWorld) {
      room_->room->RequestReset();
      return;
    }
    if (message->type == ClientMessage::Type::kRecording) {
      room_->room->SetRecording(message->record, message->task);
      return;
    }
    if (message->type == ClientMessage::Type::kPlayer) {
      room_->room->SetPlayer(message->text);
      return;
    }
    room_->room->Input(std::move(message).value());
    ++room_->stats.inputs;
  }

  void Gone() {
    if (operator_) {
      --room_->stats.operators;
      room_->room->OperatorLeft();
    } else {
      --room_->stats.spectators;
    }
  }

  websocket::stream<Stream> ws_;
  Server::Impl& server_;
  std::shared_ptr<RoomEntry> room_;  // the room it is in (kept while it is open, even if the room closes)
  bool operator_, may_note_;
  beast::flat_buffer buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  std::shared_ptr<const std::string> pending_state_;
  bool writing_ = false;
  bool closing_ = false;
  bool open_ = false;  // the WebSocket handshake is done
  std::string close_reason_;  // a refused connection's, at most 123 bytes on the wire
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
    const std::string_view path = PathOf(std::string_view(req.target().data(), req.target().size()));
    if (IsSlowRequest(path)) {
      // The store and a big reply on a worker; the write back on this connection's strand.
      auto request = std::make_shared<http::request<http::string_body>>(std::move(req));
      net::post(server_.workers, [self = shared_from_this(), request] {
        auto res = std::make_shared<http::response<http::string_body>>(self->server_.Handle(*request));
        net::post(self->stream_.get_executor(), [self, res] { self->Write(res); });
      });
      return;
    }
    Write(std::make_shared<http::response<http::string_body>>(server_.Handle(req)));
  }

  void Write(std::shared_ptr<http::response<http::string_body>> res) {
    const bool keep = res->keep_alive();
    http::async_write(stream_, *res,
                       [self = shared_from_this(), keep, res](beast::error_code ec, size_t bytes) {
                         self->server_.main->stats.bytes_sent += bytes;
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
    const bool known = role == "operator" || role == "spectator";
    std::shared_ptr<RoomEntry> room = server_.RoomOf(target);
    const Access access = room ? server_.AccessOf(room.get(), target) : Access::kNone;
    const bool allowed = access >= (role == "operator" ? Access::kDrive : Access::kRead);
    if (!known || !room || !allowed) {
      ServerStats& stats = room ? room->stats : server_.main->stats;
      ++stats.rejected;
      http::response<http::string_body> res{!room ? http::status::not_found : http::status::forbidden, req.version()};
      res.set(http::field::content_type, "text/plain");
      res.body() = !known               ? "role must be operator or spectator\n"
                   : !room              ? "room: no room '" + Query(target, "room") + "' (GET /api/rooms lists them)\n"
                   : role == "operator" ? "the operator's token of this room is needed: /ws?role=operator&token=...\n"
                                        : "a token is needed: /ws?token=...\n";
      res.prepare_payload();
      auto message = std::make_shared<http::response<http::string_body>>(std::move(res));
      http::async_write(stream_, *message, [self = shared_from_this(), message](beast::error_code, size_t) {});
      return;
    }
    std::lock_guard lock(server_.mu);
    const bool is_operator = role == "operator";
    std::string refusal;
    if (room->closed) {
      refusal = "room: room '" + room->id + "' was closed; make another (the lobby, POST /api/rooms)";
    } else if (is_operator && !room->operator_connection.expired()) {
      refusal = "role: an operator is already connected; join as a spectator (/ws?role=spectator)";
    } else if (!is_operator && room->stats.spectators.load() >= server_.options.max_spectators) {
      refusal = "role: the room is full (" + std::to_string(server_.options.max_spectators) +
                " spectators, --max-spectators); try again later";
    }
    const bool refuse = !refusal.empty();
    auto ws = std::make_shared<WsConnection<Stream>>(std::move(stream_), server_, room, is_operator && !refuse, access >= Access::kWatch);
    std::string first;
    if (refuse) {
      ++room->stats.rejected;
      first = ErrorJson(refusal);
    } else {
      first = is_operator ? room->welcome_operator : room->welcome_spectator;
      room->clients.push_back(ws);
      if (is_operator) {
        room->operator_connection = ws;
        room->room->OperatorJoined();
        ++room->stats.operators;
      } else {
        ++room->stats.spectators;
      }
    }
    ws->Accept(std::move(req), std::move(first), refusal);
  }

  Stream stream_;
  Server::Impl& server_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace
}  // namespace internal

void Server::Impl::Accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (running) Accept();
      return;
    }
    // Every state and input goes out as it is written: Nagle's algorithm would hold a small
    // message back until the last one is acknowledged (a period on a 90 Hz stream).
    socket.set_option(tcp::no_delay(true), ec);
    if (tls) {
      using TlsStream = beast::ssl_stream<beast::tcp_stream>;
      std::make_shared<internal::HttpConnection<TlsStream>>(TlsStream(beast::tcp_stream(std::move(socket)), *tls), *this)->Start();
    } else {
      std::make_shared<internal::HttpConnection<beast::tcp_stream>>(beast::tcp_stream(std::move(socket)), *this)->Start();
    }
    Accept();
  });
}

}  // namespace deimos::server
