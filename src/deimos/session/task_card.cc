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
  const bool has_objects = j.contains("objects");
  if (has_objects && (!j["objects"].is_array() || (j["objects"].empty() && card.joints.empty()))) {
    return field_error("objects", "expected a non-empty list of the world's task places (" + places + "), or joints");
  }
  if (!has_objects && card.joints.empty()) {
    return field_error("objects", "expected a non-empty list of the world's task places (" + places + "), or joints");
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
        it.key() != "$comment") {
      return field_error(it.key(), "not a task card field (name, title, text, objects, joints)");
    }
  }
  return card;
}

}  // namespace deimos::session
