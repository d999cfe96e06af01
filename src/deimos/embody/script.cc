#include "deimos/embody/script.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace deimos::embody {

namespace {

using nlohmann::json;

class Parser {
 public:
  Parser(const std::filesystem::path& source, const RigidTransform& X_WS) : source_(source.string()), X_SW_(X_WS.inverse()) {}

  Error Fail(const std::string& field, const std::string& why) const { return InvalidInput(source_ + ": " + field + ": " + why); }

  std::optional<Error> Number(const json& j, const std::string& field, const char* key, double& out, bool required,
                              double lo = -1e9, double hi = 1e9) const {
    if (!j.contains(key)) {
      if (required) return Fail(field + "." + key, "missing");
      return std::nullopt;
    }
    const json& v = j[key];
    if (!v.is_number() || !std::isfinite(v.get<double>())) return Fail(field + "." + key, "expected a number");
    out = v.get<double>();
    if (out < lo || out > hi) {
      std::ostringstream why;
      why << "expected " << lo << " .. " << hi << ", got " << out;
      return Fail(field + "." + key, why.str());
    }
    return std::nullopt;
  }

  template <int N>
  std::optional<Error> Vector(const json& j, const std::string& field, const char* key, Eigen::Matrix<double, N, 1>& out,
                              bool required) const {
    if (!j.contains(key)) {
      if (required) return Fail(field + "." + key, "missing");
      return std::nullopt;
    }
    const json& v = j[key];
    bool ok = v.is_array() && v.size() == N;
    for (int i = 0; ok && i < N; ++i) {
      ok = v[i].is_number() && std::isfinite(v[i].get<double>());
      if (ok) out(i) = v[i].get<double>();
    }
    if (!ok) return Fail(field + "." + key, "expected " + std::to_string(N) + " numbers");
    return std::nullopt;
  }

  std::optional<Error> Hand(const json& j, const std::string& field, int& hand) const {
    if (!j.contains("hand")) return Fail(field + ".hand", "missing");
    const json& v = j["hand"];
    if (v == "left") {
      hand = 0;
    } else if (v == "right") {
      hand = 1;
    } else {
      return Fail(field + ".hand", "expected \"left\" or \"right\"");
    }
    return std::nullopt;
  }

  // A point given in the world, in the stage.
  Eigen::Vector3d Point(const Eigen::Vector3d& p_W) const { return X_SW_ * p_W; }
  RigidTransform Pose(const Eigen::Vector3d& p_W, const Eigen::Vector3d& rpy) const {
    return X_SW_ * MakeTransformRpy(p_W, rpy);
  }
  // A planar pose (x, y, yaw) in the world, in the stage.
  Eigen::Vector3d Planar(double x, double y, double yaw) const {
    const RigidTransform X = X_SW_ * MakeTransformRpy(Eigen::Vector3d(x, y, 0), Eigen::Vector3d(0, 0, yaw));
    return {X.translation().x(), X.translation().y(), YawOf(X)};
  }

 private:
  std::string source_;
  RigidTransform X_SW_;
};

}  // namespace

Result<OperatorScript> ParseScript(const std::string& text, const std::filesystem::path& source, const RigidTransform& X_WS,
                                   double rate) {
  const Parser p(source, X_WS);
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers too large
    return InvalidInput(source.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) return p.Fail("(top level)", "expected an object");
  OperatorScript script;
  if (j.contains("name") && !j["name"].is_string()) return p.Fail("name", "expected a string");
  script.name = j.value("name", source.stem().string());
  if (j.contains("person")) {
    const json& person = j["person"];
    if (!person.is_object()) return p.Fail("person", "expected an object");
    VirtualPerson& v = script.person;
    if (auto e = p.Number(person, "person", "height", v.height, false, 1.0, 2.3)) return *e;
    if (auto e = p.Number(person, "person", "arm_length", v.arm_length, false, 0.4, 1.0)) return *e;
    if (auto e = p.Number(person, "person", "walking_speed", v.walking_speed, false, 0.1, 3.0)) return *e;
    if (auto e = p.Number(person, "person", "turning_speed", v.turning_speed, false, 0.1, 6.0)) return *e;
    if (auto e = p.Number(person, "person", "hand_noise", v.hand_noise, false, 0.0, 0.05)) return *e;
    double seed = 1;
    if (auto e = p.Number(person, "person", "seed", seed, false, 0, 1e15)) return *e;
    v.seed = static_cast<std::uint64_t>(seed);
  }
  script.op = std::make_unique<ScriptedOperator>(script.person, rate);
  ScriptedOperator& op = *script.op;
  if (!j.contains("steps") || !j["steps"].is_array()) return p.Fail("steps", "expected an array of activities");
  for (size_t i = 0; i < j["steps"].size(); ++i) {
    const json& s = j["steps"][i];
    const std::string f = "steps[" + std::to_string(i) + "]";
    if (!s.is_object() || !s.contains("do") || !s["do"].is_string()) return p.Fail(f + ".do", "expected the activity's name");
    const std::string what = s["do"];
    double duration = -1;
    if (auto e = p.Number(s, f, "duration", duration, false, 0.0, 3600)) return *e;
    auto dur = [&](double fallback) { return duration >= 0 ? duration : fallback; };
    int hand = -1;
    if (what == "walk_to") {
      Eigen::Vector2d xy;
      double yaw = 0;
      if (auto e = p.Vector<2>(s, f, "xy", xy, true)) return *e;
      if (auto e = p.Number(s, f, "yaw", yaw, true)) return *e;
      const Eigen::Vector3d S = p.Planar(xy.x(), xy.y(), yaw);
      op.WalkTo(S.x(), S.y(), S.z(), duration);
    } else if (what == "look_at") {
      Eigen::Vector3d xyz;
      if (auto e = p.Vector<3>(s, f, "xyz", xyz, true)) return *e;
      op.LookAt(p.Point(xyz), dur(0.5));
    } else if (what == "look_ahead") {
      op.LookAhead(dur(0.3));
    } else if (what == "reach") {
      Eigen::Vector3d xyz, rpy = Eigen::Vector3d::Zero();
      if (auto e = p.Hand(s, f, hand)) return *e;
      if (auto e = p.Vector<3>(s, f, "xyz", xyz, true)) return *e;
      if (auto e = p.Vector<3>(s, f, "rpy", rpy, false)) return *e;
      op.Reach(hand, p.Pose(xyz, rpy), dur(1.0));
    } else if (what == "rest") {
      if (auto e = p.Hand(s, f, hand)) return *e;
      op.Rest(hand, dur(0.8));
    } else if (what == "squeeze") {
      double trigger = 1;
      if (auto e = p.Hand(s, f, hand)) return *e;
      if (auto e = p.Number(s, f, "trigger", trigger, true, 0.0, 1.0)) return *e;
      op.Squeeze(hand, trigger, dur(0.3));
    } else if (what == "stick") {
      Eigen::Vector2d xy;
      if (auto e = p.Hand(s, f, hand)) return *e;
      if (auto e = p.Vector<2>(s, f, "xy", xy, true)) return *e;
      if (xy.cwiseAbs().maxCoeff() > 1) return p.Fail(f + ".xy", "expected values in -1 .. 1");
      op.Stick(hand, xy, dur(0.5));
    } else if (what == "press") {
      if (auto e = p.Hand(s, f, hand)) return *e;
      const json& b = s.contains("button") ? s["button"] : json();
      const std::string button = b.is_string() ? b.get<std::string>() : std::string();
      if (button != "a" && button != "b") return p.Fail(f + ".button", "expected \"a\" (push out) or \"b\" (pull back)");
      op.Press(hand, button == "a", dur(0.2));
    } else if (what == "crouch") {
      double eye = 0;
      if (auto e = p.Number(s, f, "eye_height", eye, true, 0.3, 2.3)) return *e;
      op.Crouch(eye, dur(1.0));
    } else if (what == "calibrate") {
      op.Calibrate();
    } else if (what == "reset_arms") {
      op.ResetArms();
    } else if (what == "wait") {
      op.Wait(dur(1.0));
    } else {
      return p.Fail(f + ".do", "unknown activity '" + what +
                                   "' (walk_to, look_at, look_ahead, reach, rest, squeeze, stick, press, crouch, "
                                   "calibrate, reset_arms, wait)");
    }
  }
  return script;
}

Result<OperatorScript> LoadScript(const std::filesystem::path& path, const RigidTransform& X_WS, double rate) {
  std::ifstream in(path);
  if (!in) return NotFound(path.string() + ": cannot read the script");
  std::stringstream text;
  text << in.rdbuf();
  return ParseScript(text.str(), path, X_WS, rate);
}

}  // namespace deimos::embody
