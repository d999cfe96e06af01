#include "deimos/session/task_card.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace deimos::session {

using nlohmann::json;

TaskCard WholeTask(const sim::WorldModel& world) {
  TaskCard card;
  if (!world.task) return card;
  card.name = world.task->name;
  card.title = world.task->name;
  for (const sim::Placement& p : world.task->places) card.objects.push_back(p.object);
  return card;
}

Result<TaskCard> LoadTaskCard(const std::filesystem::path& path, const sim::WorldModel& world) {
  std::ifstream in(path);
  if (!in) return NotFound(path.string() + ": cannot read the task card");
  std::stringstream text;
  text << in.rdbuf();
  return ParseTaskCard(text.str(), path, world);
}

Result<TaskCard> ParseTaskCard(const std::string& text, const std::filesystem::path& path, const sim::WorldModel& world) {
  const std::string file = path.string();
  auto field_error = [&](const std::string& field, const std::string& why) { return InvalidInput(file + ": " + field + ": " + why); };
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return InvalidInput(file + ": not valid JSON");
  if (!j.is_object()) return InvalidInput(file + ": expected a JSON object (name, title, text, objects)");
  std::string places;
  if (world.task) {
    for (const sim::Placement& p : world.task->places) places += (places.empty() ? "" : ", ") + p.object;
  }
  TaskCard card;
  if (!j.contains("name") || !j["name"].is_string() || j["name"].get<std::string>().empty()) {
    return field_error("name", "expected a non-empty string (the episodes' task label)");
  }
  card.name = j["name"];
  if (card.name.size() > 200) return field_error("name", "at most 200 characters");
  for (const char* key : {"title", "text"}) {
    if (j.contains(key) && !j[key].is_string()) return field_error(key, "expected a string");
  }
  card.title = j.value("title", card.name);
  card.text = j.value("text", "");
  // Goals on the furniture's joints: {"joint": NAME, "at_least": X, "at_most": Y} (one bound at least).
  if (j.contains("joints")) {
    if (!j["joints"].is_array()) return field_error("joints", "expected a list of {\"joint\", \"at_least\", \"at_most\"}");
    std::string dofs;
    for (const model::Dof& d : world.furniture->dofs()) dofs += (dofs.empty() ? "" : ", ") + d.name;
    for (size_t i = 0; i < j["joints"].size(); ++i) {
      const json& g = j["joints"][i];
      const std::string at = "joints[" + std::to_string(i) + "]";
      if (!g.is_object() || !g.contains("joint") || !g["joint"].is_string()) return field_error(at, "expected {\"joint\": NAME, ...}");
      JointGoal goal;
      goal.joint = g["joint"];
      const auto& fd = world.furniture->dofs();
      if (std::none_of(fd.begin(), fd.end(), [&](const model::Dof& d) { return d.name == goal.joint; })) {
        return field_error(at + ".joint", "'" + goal.joint + "' is not a moving joint of the furniture (" + (dofs.empty() ? "it has none" : dofs) + ")");
      }
      for (auto [key, out] : {std::pair<const char*, double*>{"at_least", &goal.at_least}, {"at_most", &goal.at_most}}) {
        if (!g.contains(key)) continue;
        if (!g[key].is_number() || !std::isfinite(g[key].get<double>())) return field_error(at + "." + key, "expected a number (m or rad)");
        *out = g[key];
      }
      if (!g.contains("at_least") && !g.contains("at_most")) return field_error(at, "expected a bound: at_least, at_most or both");
      if (goal.at_least > goal.at_most) return field_error(at, "at_least is above at_most");
      for (auto it = g.begin(); it != g.end(); ++it) {
        if (it.key() != "joint" && it.key() != "at_least" && it.key() != "at_most") return field_error(at + "." + it.key(), "not a field of a joint goal (joint, at_least, at_most)");
      }
      card.joints.push_back(goal);
    }
  }
  // Places of the card's own, on a furniture link: {"object", "link", "xyz", "yaw", "upright", "within"}.
  if (j.contains("places")) {
    if (!j["places"].is_array()) return field_error("places", "expected a list of {\"object\", \"link\", \"xyz\"}");
    std::string objects, links;
    for (const sim::WorldObject& o : world.objects) objects += (objects.empty() ? "" : ", ") + o.name;
    for (int l = 0; l < world.furniture->num_links(); ++l) links += (links.empty() ? "" : ", ") + world.furniture->link(l).name;
    for (size_t i = 0; i < j["places"].size(); ++i) {
      const json& p = j["places"][i];
      const std::string at = "places[" + std::to_string(i) + "]";
      if (!p.is_object()) return field_error(at, "expected {\"object\": NAME, \"link\": NAME, \"xyz\": [x, y, z]}");
      for (auto it = p.begin(); it != p.end(); ++it) {
        static const char* const kFields[] = {"object", "link", "xyz", "yaw", "upright", "within"};
        if (std::none_of(std::begin(kFields), std::end(kFields), [&](const char* f) { return it.key() == f; })) {
          return field_error(at + "." + it.key(), "not a field of a place (object, link, xyz, yaw, upright, within)");
        }
      }
      LinkPlace place;
      if (!p.contains("object") || !p["object"].is_string()) return field_error(at + ".object", "expected an object's name (" + objects + ")");
      place.object = p["object"];
      if (world.FindObject(place.object) < 0) return field_error(at + ".object", "'" + place.object + "' is not an object of the world (" + objects + ")");
      if (!p.contains("link") || !p["link"].is_string()) return field_error(at + ".link", "expected a furniture link's name");
      place.link = p["link"];
      place.link_index = world.furniture->FindLink(place.link).value_or(-1);
      if (place.link_index < 0) return field_error(at + ".link", "'" + place.link + "' is not a link of the furniture (" + links + ")");
      if (!p.contains("xyz") || !p["xyz"].is_array() || p["xyz"].size() != 3 ||
          std::any_of(p["xyz"].begin(), p["xyz"].end(), [](const json& v) { return !v.is_number() || !std::isfinite(v.get<double>()); })) {
        return field_error(at + ".xyz", "expected [x, y, z] (m, in the link's frame: where the object's origin rests)");
      }
      double yaw = 0;
      if (p.contains("yaw")) {
        if (!p["yaw"].is_number() || !std::isfinite(p["yaw"].get<double>())) return field_error(at + ".yaw", "expected a number (rad)");
        yaw = p["yaw"];
      }
      place.X_LO = YawFrame(Eigen::Vector3d(p["xyz"][0], p["xyz"][1], p["xyz"][2]), yaw);
      if (p.contains("upright")) {
        if (!p["upright"].is_boolean()) return field_error(at + ".upright", "expected true or false");
        place.upright = p["upright"];
      }
      if (p.contains("within")) {
        if (!p["within"].is_number() || !(p["within"].get<double>() > 0) || !std::isfinite(p["within"].get<double>())) {
          return field_error(at + ".within", "expected a distance > 0 (m)");
        }
        place.within = p["within"];
      }
      for (const LinkPlace& other : card.places) {
        if (other.object == place.object) return field_error(at + ".object", "'" + place.object + "' twice");
      }
      card.places.push_back(std::move(place));
    }
  }
  const bool has_objects = j.contains("objects");
  const bool has_goals = !card.joints.empty() || !card.places.empty();
  if ((has_objects && (!j["objects"].is_array() || (j["objects"].empty() && !has_goals))) || (!has_objects && !has_goals)) {
    return field_error("objects", "expected a non-empty list of the world's task places (" + places + "), or places, or joints");
  }
  if (has_objects && !j["objects"].empty() && !world.task) {
    return InvalidInput(file + ": the world '" + world.name + "' has no task to take places from");
  }
  const json objects = has_objects ? j["objects"] : json::array();
  for (size_t i = 0; i < objects.size(); ++i) {
    const json& o = objects[i];
    const std::string at = "objects[" + std::to_string(i) + "]";
    if (!o.is_string()) return field_error(at, "expected an object's name");
    if (!world.task->PlaceOf(o.get<std::string>())) {
      return field_error(at, "'" + o.get<std::string>() + "' is not a place of the world's task (" + places + ")");
    }
    if (std::find(card.objects.begin(), card.objects.end(), o.get<std::string>()) != card.objects.end()) {
      return field_error(at, "'" + o.get<std::string>() + "' twice");
    }
    if (std::any_of(card.places.begin(), card.places.end(), [&](const LinkPlace& p) { return p.object == o.get<std::string>(); })) {
      return field_error(at, "'" + o.get<std::string>() + "' has a place in `places` too");
    }
    card.objects.push_back(o);
  }
  // In the task's order (the state's `placed` follows it).
  std::vector<std::string> ordered;
  static const std::vector<sim::Placement> kNone;  // a world without a task: no places
  for (const sim::Placement& p : world.task ? world.task->places : kNone) {
    if (std::find(card.objects.begin(), card.objects.end(), p.object) != card.objects.end()) ordered.push_back(p.object);
  }
  card.objects = std::move(ordered);
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() != "name" && it.key() != "title" && it.key() != "text" && it.key() != "objects" && it.key() != "joints" &&
        it.key() != "places" && it.key() != "$comment") {
      return field_error(it.key(), "not a task card field (name, title, text, objects, places, joints)");
    }
  }
  return card;
}

}  // namespace deimos::session
