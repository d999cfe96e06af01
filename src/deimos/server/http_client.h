#pragma once
/// @file
/// One blocking HTTP/1.1 request to a server on loopback, on a connection of its own (Beast):
/// what the benchmarks and the tests ask the server's HTTP API with.

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <string>

namespace deimos::server {

struct HttpReply {
  int status = 0;
  std::string body;
};

/// `verb` `target` to 127.0.0.1:`port`; a body makes it a JSON request. Throws Beast's
/// system_error when the server cannot be reached.
inline HttpReply LoopbackRequest(unsigned short port, boost::beast::http::verb verb, const std::string& target,
                                 const std::string* body = nullptr) {
  namespace http = boost::beast::http;
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::resolver resolver(ioc);
  boost::beast::tcp_stream stream(ioc);
  stream.connect(resolver.resolve("127.0.0.1", std::to_string(port)));
  http::request<http::string_body> req{verb, target, 11};
  req.set(http::field::host, "localhost");
  if (body) {
    req.set(http::field::content_type, "application/json");
    req.body() = *body;
    req.prepare_payload();
  }
  http::write(stream, req);
  boost::beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  return {static_cast<int>(res.result_int()), res.body()};
}

}  // namespace deimos::server
