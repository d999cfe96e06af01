// The rooms of deimos serve: made from the catalog, listed, closed when left empty; who may do
// what in each.
#include <boost/asio/post.hpp>
#include <chrono>
#include <random>

#include "deimos/rig/gltf_export.h"
#include "deimos/server/episodes_api.h"
#include "deimos/server/protocol.h"
#include "deimos/server/server_impl.h"

namespace deimos::server {

namespace net = boost::asio;
using internal::Access;
using internal::RoomEntry;
using nlohmann::json;

namespace {

// 128 random bits as hex: a made room's token.
std::string RandomToken() {
  std::random_device random;
  std::string token;
  static const char* kHex = "0123456789abcdef";
  for (int i = 0; i < 32; ++i) token += kHex[random() % 16];
  return token;
}

double UnixNow() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

}  // namespace

Access Server::Impl::AccessOf(const RoomEntry* room, std::string_view target) const {
  const std::string given = Query(target, "token");
  if (!options.token.empty() && given == options.token) return Access::kDrive;
  if (!options.spectator_token.empty() && given == options.spectator_token) return Access::kWatch;
  if (room && !room->operator_token.empty()) {
    if (given == room->operator_token) return Access::kDrive;
    if (given == room->spectator_token) return Access::kWatch;
    // A made room on an open server: anyone sees it, only its own tokens act in it.
    return options.token.empty() ? Access::kRead : Access::kNone;
  }
  return options.token.empty() ? Access::kDrive : Access::kNone;
}

std::shared_ptr<RoomEntry> Server::Impl::RoomOf(std::string_view target) {
  const std::string id = Query(target, "room");
  if (id.empty() || id == "main") return main;
  std::lock_guard lock(mu);
  auto it = rooms.find(id);
  return it == rooms.end() ? nullptr : it->second;
}

Result<std::shared_ptr<RoomEntry>> Server::Impl::MakeRoom(std::unique_ptr<session::Session> session, session::TaskCard task,
                                                          const std::string& robot, const std::string& world, Diagnostics& d) {
  const bool made = main != nullptr;  // not the main room: one made from the catalog
  auto room = std::make_shared<RoomEntry>();
  if (task.name.empty()) task = session::WholeTask(session->sim_model().world());
  room->options = options;
  room->options.task_card = task;
  if (made) {
    room->options.task = task.name;        // its episodes are labelled with its task
    room->options.autonomous = nullptr;    // the robot alone: the main room's only
    room->options.fresh_world_per_operator = true;
  }
  room->robot = robot;
  room->world = world;
  room->created = UnixNow();
  const session::Session& s = *session;
  // The assets, once per robot and world; what the exporter says about them goes to `d`.
  const std::string key = robot + "\n" + world;
  {
    std::lock_guard lock(assets_mu);
    if (auto it = assets.find(key); it != assets.end()) room->assets = it->second;
  }
  if (!room->assets) {
    auto made = std::make_shared<internal::Assets>();
    auto robot_glb = rig::ExportGlb(s.mapping().robot(), {}, d);
    if (!robot_glb.ok()) return robot_glb.error();
    (*made)["/robot.glb"] = std::move(robot_glb).value();
    const sim::WorldModel& w = s.sim_model().world();
    auto world_glb = rig::ExportGlb(*w.furniture, {}, d);
    if (!world_glb.ok()) return world_glb.error();
    (*made)["/world.glb"] = std::move(world_glb).value();
    for (const sim::WorldObject& o : w.objects) {
      auto glb = rig::ExportGlb(*o.model, {}, d);
      if (!glb.ok()) return glb.error();
      (*made)["/objects/" + o.name + ".glb"] = std::move(glb).value();
    }
    std::lock_guard lock(assets_mu);
    room->assets = assets.emplace(key, std::move(made)).first->second;
  }
  room->welcome_operator = WelcomeJson(s, "operator", &task);
  room->welcome_spectator = WelcomeJson(s, "spectator", &task);
  room->stats.record = room->options.record && !room->options.record_db.empty();
  room->room = std::make_unique<internal::Room>(std::move(session), room->options, room->stats);
  if (made) {
    room->operator_token = RandomToken();
    room->spectator_token = RandomToken();
  }
  return room;
}

void Server::Impl::OpenRoom(const std::shared_ptr<RoomEntry>& room) {
  {
    std::lock_guard lock(mu);
    if (room->id.empty()) room->id = "r" + std::to_string(++rooms_made);
    rooms[room->id] = room;
  }
  std::weak_ptr<RoomEntry> weak = room;
  room->room->Start([this, weak](std::shared_ptr<const std::string> state) { Broadcast(weak, std::move(state)); }, *pool);
}

void Server::Impl::CloseRoom(const std::shared_ptr<RoomEntry>& room) {
  {
    std::lock_guard lock(mu);
    if (room->closed || room == main) return;
    room->closed = true;
    rooms.erase(room->id);
  }
  net::post(ioc, [this, room] {
    std::lock_guard lock(mu);
    for (auto& w : room->clients) {
      if (auto c = w.lock()) c->Close();
    }
    room->clients.clear();
  });
  // Its last episode's commit may wait for the database: never on the network thread.
  net::post(workers, [room] { room->room->Stop(); });
}

void Server::Impl::Reap() {
  reaper.expires_after(std::chrono::milliseconds(250));
  reaper.async_wait([this](boost::system::error_code ec) {
    if (ec || !running) return;
    std::vector<std::shared_ptr<RoomEntry>> idle;
    {
      std::lock_guard lock(mu);
      const auto now = std::chrono::steady_clock::now();
      for (auto& [id, room] : rooms) {
        if (room == main) continue;
        const bool empty = room->stats.operators.load() == 0 && room->stats.spectators.load() == 0;
        if (!empty) {
          room->idle_since = now;
        } else if (std::chrono::duration<double>(now - room->idle_since).count() >= options.room_idle_close) {
          idle.push_back(room);
        }
      }
    }
    for (auto& room : idle) CloseRoom(room);
    Reap();
  });
}

json Server::Impl::RoomJson(const RoomEntry& room) const {
  const ServerStats& st = room.stats;
  const bool empty = st.operators.load() == 0 && st.spectators.load() == 0;
  const double idle = std::chrono::duration<double>(std::chrono::steady_clock::now() - room.idle_since).count();
  const session::TaskCard& task = room.options.task_card;
  return json{{"id", room.id},
              {"robot", room.robot},
              {"world", room.world},
              {"task", {{"name", task.name}, {"title", task.title}, {"text", task.text}}},
              {"operator", st.operators.load() > 0},
              {"spectators", st.spectators.load()},
              {"ticks", st.ticks.load()},
              {"missed_ticks", st.missed_ticks.load()},
              {"recording", st.recording.load() > 0 ? json(st.recording.load()) : json()},
              {"episodes_recorded", st.episodes_recorded.load()},
              {"created", room.created},
              {"closes_in", &room == main.get() || !empty ? json() : json(std::max(0.0, options.room_idle_close - idle))}};
}

std::string Server::Impl::RoomsJson() {
  json list = json::array();
  std::lock_guard lock(mu);
  list.push_back(RoomJson(*main));
  for (const auto& [id, room] : rooms) {
    if (room != main) list.push_back(RoomJson(*room));
  }
  return json{{"rooms", list},
              {"max_rooms", options.max_rooms},
              {"max_spectators", options.max_spectators},
              {"tick_threads", pool->threads()},
              {"catalog", options.catalog ? json::parse(options.catalog->Json()) : json()}}
      .dump(-1, ' ', false, json::error_handler_t::replace);
}

void Server::Impl::Broadcast(const std::weak_ptr<RoomEntry>& weak, std::shared_ptr<const std::string> message) {
  net::post(ioc, [this, weak, message] {
    auto room = weak.lock();
    if (!room) return;
    std::lock_guard lock(mu);
    for (auto it = room->clients.begin(); it != room->clients.end();) {
      if (auto c = it->lock()) {
        c->Queue(message, true);
        ++it;
      } else {
        it = room->clients.erase(it);
      }
    }
  });
}

}  // namespace deimos::server
