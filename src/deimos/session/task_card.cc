#include "deimos/session/task_card.h"

#include <algorithm>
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
  if (!world.task) return InvalidInput(file + ": the world '" + world.name + "' has no task to take places from");
  std::string places;
  for (const sim::Placement& p : world.task->places) places += (places.empty() ? "" : ", ") + p.object;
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
  if (!j.contains("objects") || !j["objects"].is_array() || j["objects"].empty()) {
    return field_error("objects", "expected a non-empty list of the world's task places (" + places + ")");
  }
  for (size_t i = 0; i < j["objects"].size(); ++i) {
    const json& o = j["objects"][i];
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
  for (const sim::Placement& p : world.task->places) {
    if (std::find(card.objects.begin(), card.objects.end(), p.object) != card.objects.end()) ordered.push_back(p.object);
  }
  card.objects = std::move(ordered);
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() != "name" && it.key() != "title" && it.key() != "text" && it.key() != "objects" && it.key() != "$comment") {
      return field_error(it.key(), "not a task card field (name, title, text, objects)");
    }
  }
  return card;
}

}  // namespace deimos::session
