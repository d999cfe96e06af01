#include "deimos/server/client_message.h"

#include <algorithm>

#include <cmath>
#include <nlohmann/json.hpp>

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

}  // namespace

Result<ClientMessage> ParseClientMessage(std::string_view text) {
  if (text.size() > kMaxClientMessage) {
    return InvalidInput("message: " + std::to_string(text.size()) + " bytes, more than the " +
                        std::to_string(kMaxClientMessage) + " allowed");
  }
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return InvalidInput("message: not valid JSON");
  if (!j.is_object()) return InvalidInput("message: expected a JSON object");
  if (!j.contains("type") || !j["type"].is_string()) return Bad("type", "expected \"input\", \"reset_world\", \"recording\", \"annotate\", \"player\" or \"ping\"");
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
  if (type == "player") {
    m.type = ClientMessage::Type::kPlayer;
    const bool text = j.contains("name") && j["name"].is_string();
    const std::string name = text ? j["name"].get<std::string>() : "";
    if (!text || name.size() > 32 ||
        std::any_of(name.begin(), name.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; })) {
      return Bad("name", "expected a pseudonym of up to 32 characters, no control characters (empty: none)");
    }
    m.text = name;
    return m;
  }
  if (type != "input") {
    return Bad("type", "expected \"input\", \"reset_world\", \"recording\", \"annotate\", \"player\" or \"ping\", got \"" +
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

}  // namespace deimos::server
