// The wire protocol against its one source, protocol/protocol.schema.json (from which the web
// client's types are generated): every message the server writes follows it, every message it
// allows is decoded, and each thing it forbids is refused with an error naming the field.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "deimos/record/recorder.h"
#include "deimos/common/testing.h"
#include "deimos/server/client_message.h"
#include "deimos/server/episodes_api.h"
#include "deimos/server/protocol.h"
#include "deimos/server/test/serving.h"
#include "deimos/session/recording.h"
#include "deimos/session/tick.h"

namespace deimos::server {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const json& Schema() {
  static const json schema = [] {
    std::ifstream in(deimos::testing::SourceDir() / "protocol/protocol.schema.json");
    return json::parse(in);
  }();
  return schema;
}

// The subset of JSON Schema the protocol uses (listed in its $comment). Appends to `errors` one
// line per violation, with the JSON path.
void Validate(const json& s, const json& v, const std::string& path, std::vector<std::string>& errors) {
  auto fail = [&](const std::string& why) { errors.push_back((path.empty() ? "(root)" : path) + ": " + why); };
  if (s.contains("$ref")) {
    const std::string ref = s["$ref"];
    Validate(Schema()["$defs"][ref.substr(std::string("#/$defs/").size())], v, path, errors);
    return;
  }
  if (s.contains("oneOf")) {
    int matches = 0;
    for (const json& option : s["oneOf"]) {
      std::vector<std::string> e;
      Validate(option, v, path, e);
      matches += e.empty();
    }
    if (matches != 1) fail("matches " + std::to_string(matches) + " of the oneOf alternatives, not one");
    return;
  }
  if (s.contains("const") && v != s["const"]) fail("expected " + s["const"].dump());
  if (s.contains("enum") && std::find(s["enum"].begin(), s["enum"].end(), v) == s["enum"].end()) fail("not one of " + s["enum"].dump());
  if (!s.contains("type")) return;
  // One type, or a list of them ({"type": ["number", "null"]}).
  auto is = [&](const std::string& type) {
    return type == "null"      ? v.is_null()
           : type == "boolean" ? v.is_boolean()
           : type == "string"  ? v.is_string()
           : type == "integer" ? v.is_number_integer() || (v.is_number_float() && v.get<double>() == std::floor(v.get<double>()))
           : type == "number"  ? v.is_number()
           : type == "array"   ? v.is_array()
           : type == "object"  ? v.is_object()
                               : false;
  };
  const std::string type = s["type"].is_array() ? s["type"].dump() : s["type"].get<std::string>();
  const bool ok = s["type"].is_array() ? std::any_of(s["type"].begin(), s["type"].end(), [&](const json& t) { return is(t); }) : is(type);
  if (!ok) {
    fail("expected " + type + ", got " + v.dump().substr(0, 40));
    return;
  }
  if (v.is_number()) {
    if (s.contains("minimum") && v.get<double>() < s["minimum"].get<double>()) fail("below the minimum " + s["minimum"].dump());
    if (s.contains("maximum") && v.get<double>() > s["maximum"].get<double>()) fail("above the maximum " + s["maximum"].dump());
  }
  if (v.is_string()) {
    const size_t n = v.get<std::string>().size();
    if (s.contains("minLength") && n < s["minLength"].get<size_t>()) fail("shorter than " + s["minLength"].dump());
    if (s.contains("maxLength") && n > s["maxLength"].get<size_t>()) fail("longer than " + s["maxLength"].dump());
  }
  if (v.is_array()) {
    if (s.contains("minItems") && v.size() < s["minItems"].get<size_t>()) fail("fewer than " + s["minItems"].dump() + " items");
    if (s.contains("maxItems") && v.size() > s["maxItems"].get<size_t>()) fail("more than " + s["maxItems"].dump() + " items");
    for (size_t i = 0; i < v.size(); ++i) {
      const std::string at = path + "[" + std::to_string(i) + "]";
      if (s.contains("prefixItems") && i < s["prefixItems"].size()) {
        Validate(s["prefixItems"][i], v[i], at, errors);
      } else if (s.contains("items")) {
        Validate(s["items"], v[i], at, errors);
      }
    }
  }
  if (v.is_object()) {
    const json required = s.value("required", json::array());
    for (const json& r : required) {
      if (!v.contains(r.get<std::string>())) fail("missing " + r.get<std::string>());
    }
    const json properties = s.value("properties", json::object());
    for (const auto& [key, value] : v.items()) {
      const std::string at = path.empty() ? key : path + "." + key;
      if (properties.contains(key)) {
        Validate(properties[key], value, at, errors);
      } else if (s.value("additionalProperties", true) == false) {
        errors.push_back(at + ": not in the schema");
      }
    }
  }
}

std::vector<std::string> Check(const std::string& def, const json& v) {
  std::vector<std::string> errors;
  Validate(Schema()["$defs"][def], v, "", errors);
  return errors;
}

std::string Lines(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& s : v) out += s + "\n";
  return out;
}

TEST(ProtocolTest, WhatTheServerWritesFollowsTheSchema) {
  auto session = testing::KitchenSession();
  ASSERT_TRUE(session);
  for (const char* role : {"operator", "spectator"}) {
    const json welcome = json::parse(WelcomeJson(*session, role));
    EXPECT_TRUE(Check("Welcome", welcome).empty()) << Lines(Check("Welcome", welcome));
    EXPECT_TRUE(Check("ServerMessage", welcome).empty());
    // The task's places, in the world: the cup's on the island, 0.28 m in from its edge.
    const json& places = welcome["world"]["task"]["places"];
    ASSERT_EQ(places.size(), 3u);
    EXPECT_EQ(places[1]["object"], "cup");
    EXPECT_NEAR(places[1]["pose"][0].get<double>(), -1.30, 1e-6);
    EXPECT_NEAR(places[1]["pose"][2].get<double>(), 0.92, 1e-6);
    EXPECT_EQ(places[2]["upright"], false) << "the spoon lies";
  }
  // A task card: only its places.
  session::TaskCard card{"cup-to-island", "Put the cup on the island", "", {"cup"}, {}, {}};
  const json carded = json::parse(WelcomeJson(*session, "operator", &card));
  EXPECT_TRUE(Check("Welcome", carded).empty()) << Lines(Check("Welcome", carded));
  EXPECT_EQ(carded["world"]["task"]["name"], "cup-to-island");
  EXPECT_EQ(carded["world"]["task"]["title"], "Put the cup on the island");
  ASSERT_EQ(carded["world"]["task"]["places"].size(), 1u);
  EXPECT_EQ(carded["world"]["task"]["places"][0]["object"], "cup");
  // A place on the drawer: in the world where the drawer is now, and in the drawer's frame (the
  // client's ghost moves with it); then the goal on the drawer's joint.
  auto in_drawer = session::LoadTaskCard(deimos::testing::SourceDir() / "worlds/kitchen/tasks/cup_in_drawer.json",
                                         session->sim_model().world());
  ASSERT_TRUE(in_drawer.ok()) << in_drawer.error().message;
  const json drawer = json::parse(WelcomeJson(*session, "operator", &*in_drawer));
  EXPECT_TRUE(Check("Welcome", drawer).empty()) << Lines(Check("Welcome", drawer));
  const json& drawer_places = drawer["world"]["task"]["places"];
  ASSERT_EQ(drawer_places.size(), 1u);
  EXPECT_EQ(drawer_places[0]["link"], "drawer");
  EXPECT_NEAR(drawer_places[0]["link_pose"][0].get<double>(), -0.15, 1e-12);
  EXPECT_NEAR(drawer_places[0]["pose"][0].get<double>(), 1.45 - 0.15, 1e-9) << "the drawer shut: its origin at x 1.45";
  EXPECT_NEAR(drawer_places[0]["pose"][2].get<double>(), 0.63 - 0.055, 1e-9);
  EXPECT_EQ(drawer["world"]["task"]["goals"][0]["joint"], "drawer_joint");
  EXPECT_TRUE(drawer["world"]["task"]["goals"][0]["at_least"].is_null());
  EXPECT_EQ(drawer["world"]["task"]["goals"][0]["at_most"], 0.02);
  const json error = json::parse(ErrorJson("hands[1].trigger: expected a number in 0 .. 1"));
  EXPECT_TRUE(Check("ErrorMessage", error).empty()) << Lines(Check("ErrorMessage", error));
  // Every state of a whole episode (grasps, supports, the cup carried), with and without a
  // recording under way.
  auto script = embody::LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts/cup_to_island.json",
                                   session->sim_model().world().X_WB_start);
  ASSERT_TRUE(script.ok());
  session::ScriptCommander commander(*script->op);
  std::string state;
  int states = 0, with_events = 0, holding = 0, cup_placed = 0;
  std::vector<std::string> errors;
  session::TaskProgress attempt;  // the operator's attempt at the breakfast, in every other state
  attempt.Start(*session);
  session::Run(*session, commander, nullptr, [&](const session::Session& s, const session::Command&) {
    attempt.Update(s);
    StateJson(s, static_cast<std::uint64_t>(s.ticks()), 7, true, state, states % 2 ? 3 : 0, states % 2 ? "recording" : "ready",
              states % 2 ? &attempt : nullptr);
    const json j = json::parse(state);
    if (states % 2) {
      EXPECT_EQ(j["task"]["placed"].size(), 3u);
      cup_placed += j["task"]["placed"][1].get<bool>();
    } else {
      EXPECT_TRUE(j["task"].is_null());
    }
    if (errors.empty()) errors = Check("State", j);
    ++states;
    with_events += !j["events"].empty();
    holding += !j["arms"][0]["holding"].is_null() || !j["arms"][1]["holding"].is_null();
  });
  EXPECT_TRUE(errors.empty()) << Lines(errors);
  EXPECT_GT(with_events, 0);
  EXPECT_GT(holding, 0) << "the states while the cup was held were checked too";
  EXPECT_GT(cup_placed, 0) << "the state said when the simulation judged the cup placed";
}

// A valid input message with every optional field, the base of the refusals below.
json FullInput() {
  const json hand = {{"p", {0.6, -0.25, 1.0}}, {"q", {0, 0, 0, 1}}, {"trigger", 0.5}, {"grip", 0.1},
                     {"stick", {0.2, -0.3}}, {"a", false}, {"b", true}, {"stick_press", false}};
  return {{"type", "input"}, {"seq", 12}, {"t", 3.5}, {"head", {{"p", {0, 0, 1.64}}, {"q", {0, 0, 0, 1}}}},
          {"hands", {hand, nullptr}}, {"reset_arms", false}, {"calibrate", true}};
}

TEST(ProtocolTest, TheDecoderTakesWhatTheSchemaAllows) {
  std::vector<json> messages = {FullInput(), {{"type", "input"}}, {{"type", "reset_world"}}, {{"type", "ping"}, {"t", 12.5}},
                                {{"type", "recording"}, {"record", true}, {"task", "cup to island"}},
                                {{"type", "annotate"}, {"text", std::string(500, 'x')}}};
  for (const fs::path& f : fs::directory_iterator(deimos::testing::SourceDir() / "src/deimos/server/fuzz/corpus")) {
    std::ifstream in(f);
    messages.push_back(json::parse(in));
  }
  for (const json& m : messages) {
    SCOPED_TRACE(m.dump());
    EXPECT_TRUE(Check("ClientMessage", m).empty()) << Lines(Check("ClientMessage", m));
    auto parsed = ParseClientMessage(m.dump());
    EXPECT_TRUE(parsed.ok()) << parsed.error().message;
  }
}

// Walks a message schema and, for every bounded number, boolean, bounded string and required
// field in it, makes the valid `base` violate that one rule; the schema must say no and so must
// the decoder, naming the field (`hands[0].trigger: ...`).
void Violations(const json& s, const json& base, const json::json_pointer& at, const std::string& field,
                std::vector<std::pair<json, std::string>>& out) {
  if (s.contains("$ref")) {
    const std::string ref = s["$ref"];
    return Violations(Schema()["$defs"][ref.substr(8)], base, at, field, out);
  }
  if (s.contains("oneOf")) {  // the first alternative that the base's value takes
    for (const json& option : s["oneOf"]) {
      std::vector<std::string> e;
      Validate(option, base[at], field, e);
      if (e.empty()) return Violations(option, base, at, field, out);
    }
    return;
  }
  if (!s.is_object()) return;  // `true`-like schemas (no constraint)
  const std::string type = s.value("type", "");
  auto with = [&](const json& value) {
    json m = base;
    m[at] = value;
    out.push_back({m, field});
  };
  if (type == "number" || type == "integer") {
    if (s.contains("maximum")) with(s["maximum"].get<double>() + 1);
    if (s.contains("minimum")) with(s["minimum"].get<double>() - 1);
    with("1");
  } else if (type == "boolean") {
    with(1);
  } else if (type == "string") {
    if (s.contains("maxLength")) with(std::string(s["maxLength"].get<size_t>() + 1, 'x'));
    with(5);
  } else if (type == "array") {
    if (s.contains("maxItems")) {
      json longer = base[at];
      longer.push_back(longer.back());
      with(longer);
    }
    for (size_t i = 0; i < base[at].size(); ++i) {
      const json& item = s.contains("prefixItems") && i < s["prefixItems"].size() ? s["prefixItems"][i] : s.value("items", json::object());
      Violations(item, base, at / i, field + "[" + std::to_string(i) + "]", out);
    }
  } else if (type == "object") {
    const json required = s.value("required", json::array());
    for (const json& r : required) {
      json m = base;
      m[at].erase(r.get<std::string>());
      if (r != "type") out.push_back({m, at.empty() ? r.get<std::string>() : field + "." + r.get<std::string>()});
    }
    const json properties = s.value("properties", json::object());  // not a temporary: items() refers to it
    for (const auto& [key, sub] : properties.items()) {
      if (key == "type" || !base[at].contains(key)) continue;
      Violations(sub, base, at / key, field.empty() ? key : field + "." + key, out);
    }
  }
}

TEST(ProtocolTest, TheDecoderRefusesWhatTheSchemaForbidsNamingTheField) {
  const std::vector<std::pair<std::string, json>> bases = {
      {"InputMessage", FullInput()},
      {"PingMessage", {{"type", "ping"}, {"t", 1.5}}},
      {"RecordingMessage", {{"type", "recording"}, {"record", true}, {"task", "cup"}}},
      {"AnnotateMessage", {{"type", "annotate"}, {"text", "hello"}}}};
  int checked = 0;
  for (const auto& [def, base] : bases) {
    std::vector<std::pair<json, std::string>> bad;
    Violations(Schema()["$defs"][def], base, json::json_pointer(), "", bad);
    for (const auto& [m, field] : bad) {
      SCOPED_TRACE(m.dump());
      if (Check(def, m).empty()) continue;  // a change the schema itself allows (not a violation)
      ++checked;
      auto parsed = ParseClientMessage(m.dump());
      ASSERT_FALSE(parsed.ok()) << "the schema refuses " << field << " but the decoder took it";
      // A field of a pose (p, q) is named by its pose; the rest by their own path.
      const std::string& message = parsed.error().message;
      const std::string named = field.substr(0, field.find('['));
      const std::string owner = field.rfind(".p") != std::string::npos || field.rfind(".q") != std::string::npos
                                    ? field.substr(0, field.find_last_of('.'))
                                    : named;
      EXPECT_TRUE(message.rfind(named, 0) == 0 || message.rfind(owner, 0) == 0 || message.rfind("message", 0) == 0)
          << "refused " << field << " with: " << message;
    }
  }
  std::printf("%d schema violations, each refused by the decoder\n", checked);
  EXPECT_GT(checked, 40);
}

TEST(ProtocolTest, TheEpisodesApiFollowsTheSchema) {
  auto session = testing::KitchenSession();
  ASSERT_TRUE(session);
  const fs::path file = deimos::testing::TempDir("protocol_api") / "episodes.db";
  {
    auto store = record::OpenSqliteStore(file);
    ASSERT_TRUE(store.ok());
    auto recorder = record::Recorder::Start(std::move(store).value(), session::EpisodeInfoOf(*session, "cup to island", "test"));
    ASSERT_TRUE(recorder.ok());
    testing::RecordScript(*session, "cup_to_island", **recorder);
    ASSERT_TRUE((*recorder)->Finish(1).ok());
  }
  const model::RobotModel& robot = session->mapping().robot();
  const ApiReply list = EpisodesReply(file.string(), robot, "/api/episodes", "/api/episodes");
  ASSERT_EQ(list.status, 200) << list.body;
  const json episodes = json::parse(list.body);
  ASSERT_EQ(episodes.size(), 1u);
  EXPECT_TRUE(Check("EpisodeInfo", episodes[0]).empty()) << Lines(Check("EpisodeInfo", episodes[0]));
  const ApiReply one = EpisodesReply(file.string(), robot, "/api/episodes/1", "/api/episodes/1");
  ASSERT_EQ(one.status, 200) << one.body;
  const json episode = json::parse(one.body);
  EXPECT_TRUE(Check("Episode", episode).empty()) << Lines(Check("Episode", episode));
  EXPECT_FALSE(episode["pick_and_places"].empty());
  const ApiReply frames = EpisodesReply(file.string(), robot, "/api/episodes/1/frames", "/api/episodes/1/frames?limit=300&links=1");
  ASSERT_EQ(frames.status, 200) << frames.body.substr(0, 200);
  const json f = json::parse(frames.body);
  EXPECT_TRUE(Check("Frames", f).empty()) << Lines(Check("Frames", f));
  EXPECT_EQ(f["tick"].size(), 300u);
}

}  // namespace
}  // namespace deimos::server
