#include "deimos/server/protocol.h"

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "deimos/session/session.h"

namespace deimos::server {

namespace {

using nlohmann::json;

void Append(std::string& out, const char* format, double v) {
  char buf[48];
  const int n = std::snprintf(buf, sizeof buf, format, v);
  out.append(buf, static_cast<size_t>(std::max(0, n)));
}

void AppendPose(std::string& out, const RigidTransform& X) {
  const Eigen::Quaterniond q(X.linear());
  out += '[';
  for (int i = 0; i < 3; ++i) {
    Append(out, "%.5f", X.translation()(i));
    out += ',';
  }
  Append(out, "%.6f,", q.x());
  Append(out, "%.6f,", q.y());
  Append(out, "%.6f,", q.z());
  Append(out, "%.6f", q.w());
  out += ']';
}

void AppendString(std::string& out, std::string_view s) {
  out += '"';
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out += c;
  }
  out += '"';
}

}  // namespace

std::string WelcomeJson(const session::Session& session, std::string_view role, const session::TaskCard* card) {
  const model::RobotModel& robot = session.mapping().robot();
  const sim::WorldModel& world = session.sim_model().world();
  json dofs = json::array();
  for (const model::Dof& d : robot.dofs()) {
    json dof = {{"name", d.name}};
    if (d.bounded) {
      dof["lower"] = d.lower;
      dof["upper"] = d.upper;
    }
    dofs.push_back(dof);
  }
  json arms = json::array();
  for (const embody::ArmProfile& a : session.mapping().profile().arms) {
    arms.push_back({{"name", a.name}, {"hand", a.hand == 0 ? "left" : "right"}, {"tip", a.tip}});
  }
  json objects = json::array();
  for (const sim::WorldObject& o : world.objects) objects.push_back({{"name", o.name}, {"glb", "/objects/" + o.name + ".glb"}});
  json furniture_dofs = json::array();
  for (const model::Dof& d : world.furniture->dofs()) furniture_dofs.push_back(d.name);
  // The task's places in the world (what the client draws as ghosts), the object's own
  // orientation at its place.
  json task = nullptr;
  const session::TaskCard whole = session::WholeTask(world);
  if (!card) card = &whole;
  if ((world.task && !card->objects.empty()) || !card->joints.empty() || !card->places.empty()) {
    json places = json::array(), goals = json::array();
    for (const session::JointGoal& g : card->joints) {
      goals.push_back({{"joint", g.joint}, {"at_least", g.at_least > -1e299 ? json(g.at_least) : json()},
                       {"at_most", g.at_most < 1e299 ? json(g.at_most) : json()}});
    }
    static const std::vector<sim::Placement> kNone;  // a world without a task: no places
    for (const sim::Placement& p : world.task ? world.task->places : kNone) {
      if (std::find(card->objects.begin(), card->objects.end(), p.object) == card->objects.end()) continue;
      const RigidTransform X = world.task->X_WO(p);
      const Eigen::Quaterniond q(X.linear());
      places.push_back({{"object", p.object},
                        {"pose", {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()}},
                        {"upright", p.upright}});
    }
    // A place on a furniture link moves with it: its pose in the link's frame too, and where
    // the link is now.
    for (const session::LinkPlace& p : card->places) {
      const RigidTransform X = session::PlaceInWorld(session, p);
      const Eigen::Quaterniond q(X.linear()), q_L(p.X_LO.linear());
      const Eigen::Vector3d& t_L = p.X_LO.translation();
      places.push_back({{"object", p.object},
                        {"pose", {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()}},
                        {"upright", p.upright},
                        {"link", p.link},
                        {"link_pose", {t_L.x(), t_L.y(), t_L.z(), q_L.x(), q_L.y(), q_L.z(), q_L.w()}}});
    }
    task = {{"name", card->name}, {"title", card->title}, {"text", card->text}, {"places", places}, {"goals", goals}};
  }
  const RigidTransform X_WS = world.X_WB_start;
  json j = {{"type", "welcome"},
            {"protocol", kProtocolVersion},
            {"role", role},
            {"rate", session.rate()},
            {"robot", {{"name", robot.name()}, {"glb", "/robot.glb"}, {"dofs", dofs}, {"arms", arms},
                       {"eye_link", robot.link(session.mapping().profile().eye_link).name},
                       {"base", session.mapping().profile().fixed_base ? "fixed" : "mobile"}}},
            {"world", {{"name", world.name}, {"glb", "/world.glb"}, {"objects", objects}, {"dofs", furniture_dofs}, {"task", task}}},
            {"stage", {{"p", {X_WS.translation().x(), X_WS.translation().y(), X_WS.translation().z()}},
                       {"yaw", YawOf(X_WS)}}}};
  return j.dump();
}

void StateJson(const session::Session& session, std::uint64_t tick, std::uint64_t input_seq, bool operator_connected,
               std::string& out, std::int64_t recording, const char* recording_state, const session::TaskProgress* task) {
  const sim::WorldState& w = session.world();
  const embody::BodyOutput& body = session.body();
  out.clear();
  out += "{\"type\":\"state\",\"tick\":";
  Append(out, "%.0f", static_cast<double>(tick));
  out += ",\"t\":";
  Append(out, "%.4f", w.time());
  out += ",\"input_seq\":";
  Append(out, "%.0f", static_cast<double>(input_seq));
  out += operator_connected ? ",\"operator\":true" : ",\"operator\":false";
  out += ",\"recording\":";
  if (recording > 0) {
    Append(out, "%.0f", static_cast<double>(recording));
  } else {
    out += "null";
  }
  out += ",\"recording_state\":";
  if (recording_state) {
    out += '"';
    out += recording_state;
    out += '"';
  } else {
    out += "null";
  }
  out += ",\"task\":";
  if (task && task->started()) {
    out += "{\"elapsed\":";
    Append(out, "%.2f", task->elapsed(session));
    out += task->done() ? ",\"done\":true,\"placed\":[" : ",\"done\":false,\"placed\":[";
    for (size_t i = 0; i < task->placed().size(); ++i) {
      if (i) out += ',';
      out += task->placed()[i] ? "true" : "false";
    }
    out += "]}";
  } else {
    out += "null";
  }
  out += ",\"base\":";
  AppendPose(out, w.X_WB());
  out += ",\"body\":{\"scale\":";
  Append(out, "%.5f", body.body_scale);
  out += ",\"centre\":[";
  Append(out, "%.4f", body.body_centre.x());
  out += ',';
  Append(out, "%.4f", body.body_centre.y());
  out += "]},\"q\":[";
  const auto q = w.robot_q();
  for (size_t i = 0; i < q.size(); ++i) {
    if (i) out += ',';
    Append(out, "%.5f", q[i]);
  }
  out += "],\"furniture_q\":[";
  thread_local std::vector<double> furniture_q;
  w.FurnitureConfiguration(furniture_q);
  for (size_t i = 0; i < furniture_q.size(); ++i) {
    if (i) out += ',';
    Append(out, "%.5f", furniture_q[i]);
  }
  out += "],\"objects\":[";
  for (int o = 0; o < session.sim_model().num_objects(); ++o) {
    if (o) out += ',';
    AppendPose(out, w.ObjectPose(o));
  }
  out += "],\"arms\":[";
  for (size_t a = 0; a < body.arms.size(); ++a) {
    const embody::ArmOutput& arm = body.arms[a];
    if (a) out += ',';
    out += arm.attached ? "{\"attached\":true,\"reason\":null" : "{\"attached\":false,\"reason\":";
    if (!arm.attached) AppendString(out, embody::ToString(arm.reason));
    out += arm.hand == 0 ? ",\"hand\":\"left\"" : ",\"hand\":\"right\"";
    out += arm.resting ? ",\"resting\":true" : ",\"resting\":false";
    out += ",\"error\":";
    Append(out, "%.4f", arm.position_error);
    out += ",\"target\":";
    AppendPose(out, arm.X_WC_target);
    out += ",\"gripper\":";
    Append(out, "%.3f", w.GripOf(static_cast<int>(a)).closure);
    out += ",\"holding\":";
    const int held = a < static_cast<size_t>(session.sim_model().num_grippers()) ? w.held_object(static_cast<int>(a)) : -1;
    if (held >= 0) {
      AppendString(out, session.sim_model().world().objects[held].name);
    } else {
      out += "null";
    }
    out += '}';
  }
  out += "],\"events\":[";
  bool first = true;
  for (const auto& e : session.body_events()) {
    if (!first) out += ',';
    first = false;
    out += session.ToJson(e);
  }
  for (const auto& e : w.events()) {
    if (!first) out += ',';
    first = false;
    out += session.ToJson(e);
  }
  out += "]}";
}

std::string ErrorJson(std::string_view message) {
  std::string out = "{\"type\":\"error\",\"message\":";
  AppendString(out, message);
  out += '}';
  return out;
}

}  // namespace deimos::server
