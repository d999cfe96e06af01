#include "deimos/server/protocol.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "deimos/server/session.h"

namespace deimos::server {

namespace {

using nlohmann::json;

Error Bad(const std::string& field, const std::string& why) { return InvalidInput(field + ": " + why); }

std::optional<Error> Number(const json& j, const std::string& field, double& out, double lo, double hi) {
  if (!j.is_number()) return Bad(field, "expected a number");
  out = j.get<double>();
  if (!std::isfinite(out) || out < lo || out > hi) {
    char why[96];
    std::snprintf(why, sizeof why, "expected a number in %g .. %g", lo, hi);
    return Bad(field, why);
  }
  return std::nullopt;
}

std::optional<Error> Bool(const json& j, const char* key, const std::string& field, bool& out) {
  if (!j.contains(key)) return std::nullopt;
  if (!j[key].is_boolean()) return Bad(field + "." + key, "expected true or false");
  out = j[key].get<bool>();
  return std::nullopt;
}

// {"p": [x, y, z], "q": [x, y, z, w]} in the stage frame.
std::optional<Error> Pose(const json& j, const std::string& field, RigidTransform& X) {
  if (!j.is_object()) return Bad(field, "expected {\"p\": [x, y, z], \"q\": [x, y, z, w]}");
  if (!j.contains("p") || !j["p"].is_array() || j["p"].size() != 3) return Bad(field + ".p", "expected [x, y, z]");
  if (!j.contains("q") || !j["q"].is_array() || j["q"].size() != 4) return Bad(field + ".q", "expected [x, y, z, w]");
  Eigen::Vector3d p;
  double q[4];
  for (int i = 0; i < 3; ++i) {
    if (auto e = Number(j["p"][i], field + ".p[" + std::to_string(i) + "]", p(i), -100, 100)) return e;
  }
  for (int i = 0; i < 4; ++i) {
    if (auto e = Number(j["q"][i], field + ".q[" + std::to_string(i) + "]", q[i], -2, 2)) return e;
  }
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (norm < 0.5 || norm > 1.5) return Bad(field + ".q", "expected a unit quaternion");
  X = MakeTransform(p, q[0], q[1], q[2], q[3]);
  return std::nullopt;
}

std::optional<Error> Hand(const json& j, const std::string& field, embody::ControllerInput& c) {
  c = embody::ControllerInput{};
  if (j.is_null()) return std::nullopt;  // not connected
  if (!j.is_object()) return Bad(field, "expected an object or null");
  c.connected = true;
  if (auto e = Pose(j, field, c.X_SG)) return e;
  if (j.contains("trigger")) {
    if (auto e = Number(j["trigger"], field + ".trigger", c.trigger, 0, 1)) return e;
  }
  if (j.contains("grip")) {
    if (auto e = Number(j["grip"], field + ".grip", c.grip, 0, 1)) return e;
  }
  if (j.contains("stick")) {
    const json& s = j["stick"];
    if (!s.is_array() || s.size() != 2) return Bad(field + ".stick", "expected [x, y]");
    for (int i = 0; i < 2; ++i) {
      if (auto e = Number(s[i], field + ".stick[" + std::to_string(i) + "]", c.thumbstick(i), -1, 1)) return e;
    }
  }
  if (auto e = Bool(j, "a", field, c.button_a)) return e;
  if (auto e = Bool(j, "b", field, c.button_b)) return e;
  if (auto e = Bool(j, "stick_press", field, c.thumbstick_press)) return e;
  return std::nullopt;
}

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

Result<ClientMessage> ParseClientMessage(std::string_view text) {
  if (text.size() > kMaxClientMessage) {
    return InvalidInput("message: " + std::to_string(text.size()) + " bytes, more than the " +
                        std::to_string(kMaxClientMessage) + " allowed");
  }
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return InvalidInput("message: not valid JSON");
  if (!j.is_object()) return InvalidInput("message: expected a JSON object");
  if (!j.contains("type") || !j["type"].is_string()) return Bad("type", "expected \"input\", \"reset_world\", \"recording\", \"annotate\" or \"ping\"");
  const std::string type = j["type"];
  ClientMessage m;
  if (type == "ping") {
    m.type = ClientMessage::Type::kPing;
    if (j.contains("t")) {
      if (auto e = Number(j["t"], "t", m.client_time, -1e12, 1e12)) return *e;
    }
    return m;
  }
  if (type == "reset_world") {
    m.type = ClientMessage::Type::kResetWorld;
    return m;
  }
  if (type == "recording") {
    m.type = ClientMessage::Type::kRecording;
    if (!j.contains("record") || !j["record"].is_boolean()) return Bad("record", "expected true (start) or false (stop)");
    m.record = j["record"];
    if (j.contains("task")) {
      if (!j["task"].is_string() || j["task"].get<std::string>().size() > 200) return Bad("task", "expected a label of up to 200 characters");
      m.task = j["task"];
    }
    return m;
  }
  if (type == "annotate") {
    m.type = ClientMessage::Type::kAnnotate;
    if (!j.contains("text") || !j["text"].is_string() || j["text"].get<std::string>().empty() ||
        j["text"].get<std::string>().size() > 500) {
      return Bad("text", "expected a note of 1 to 500 characters");
    }
    m.text = j["text"];
    return m;
  }
  if (type != "input") {
    return Bad("type", "expected \"input\", \"reset_world\", \"recording\", \"annotate\" or \"ping\", got \"" +
                           type.substr(0, 40) + "\"");
  }
  if (j.contains("seq")) {
    if (!j["seq"].is_number_unsigned()) return Bad("seq", "expected a counter (0, 1, 2, ...)");
    m.seq = j["seq"].get<std::uint64_t>();
  }
  embody::OperatorInput& in = m.input;
  if (auto e = Number(j.value("t", json(0.0)), "t", in.time, 0, 1e9)) return *e;
  in.headset_connected = j.contains("head") && !j["head"].is_null();
  if (in.headset_connected) {
    if (auto e = Pose(j["head"], "head", in.X_SH)) return *e;
  }
  if (j.contains("hands")) {
    const json& hands = j["hands"];
    if (!hands.is_array() || hands.size() != 2) return Bad("hands", "expected [left, right] (each an object or null)");
    for (int h = 0; h < 2; ++h) {
      if (auto e = Hand(hands[h], "hands[" + std::to_string(h) + "]", in.hands[h])) return *e;
    }
  }
  if (auto e = Bool(j, "reset_arms", "message", in.reset_arms)) return *e;
  if (auto e = Bool(j, "calibrate", "message", in.calibrate)) return *e;
  return m;
}

std::string WelcomeJson(const Session& session, std::string_view role) {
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
  const RigidTransform X_WS = world.X_WB_start;
  json j = {{"type", "welcome"},
            {"protocol", kProtocolVersion},
            {"role", role},
            {"rate", session.rate()},
            {"robot", {{"name", robot.name()}, {"glb", "/robot.glb"}, {"dofs", dofs}, {"arms", arms},
                       {"eye_link", robot.link(session.mapping().profile().eye_link).name}}},
            {"world", {{"name", world.name}, {"glb", "/world.glb"}, {"objects", objects}, {"dofs", furniture_dofs}}},
            {"stage", {{"p", {X_WS.translation().x(), X_WS.translation().y(), X_WS.translation().z()}},
                       {"yaw", std::atan2(X_WS.linear()(1, 0), X_WS.linear()(0, 0))}}}};
  return j.dump();
}

void StateJson(const Session& session, std::uint64_t tick, std::uint64_t input_seq, bool operator_connected,
               std::string& out, std::int64_t recording, const char* recording_state) {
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
  out += ",\"base\":";
  AppendPose(out, w.X_WB());
  out += ",\"q\":[";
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
    out += arm.attached ? "{\"attached\":true" : "{\"attached\":false";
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
