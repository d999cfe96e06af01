#pragma once
// What the server module's tests share: a server made from a session, failing the test on any
// warning its assets give (the project's own models must load clean).
#include <gtest/gtest.h>

#include <memory>

#include "deimos/server/http_server.h"
#include "deimos/session/test/kitchen.h"

namespace deimos::server::testing {

using session::testing::KitchenSession;
using session::testing::RecordScript;

inline Result<std::unique_ptr<Server>> CreateServer(std::unique_ptr<session::Session> session, ServerOptions options) {
  Diagnostics d;
  auto server = Server::Create(std::move(session), std::move(options), d);
  EXPECT_TRUE(d.empty()) << d.Format();
  return server;
}

}  // namespace deimos::server::testing
