#include "deimos/session/catalog.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "deimos/embody/profile.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::session {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

template <class T>
std::string NamesOf(const std::vector<T>& items) {
  std::string names;
  for (const T& i : items) names += (names.empty() ? "" : ", ") + i.name;
  return names;
}

}  // namespace

Result<std::shared_ptr<const Catalog>> Catalog::Load(const std::vector<CatalogRobot>& robots, const std::vector<fs::path>& worlds,
                                                     const std::vector<fs::path>& package_path, Diagnostics& diagnostics,
                                                     SessionOptions options) {
  if (robots.empty() || worlds.empty()) return InvalidInput("a catalog needs a robot and a world");
  auto catalog = std::shared_ptr<Catalog>(new Catalog());
  catalog->options_ = std::move(options);
  for (const CatalogRobot& r : robots) {
    model::UrdfLoadOptions load;
    load.package_path = package_path;
    auto robot = model::LoadUrdfFile(r.urdf, load, diagnostics);
    if (!robot.ok()) return robot.error();
    auto profile = embody::LoadProfile(r.profile, **robot);
    if (!profile.ok()) return profile.error();
    const std::string name = (*robot)->name();
    if (std::any_of(catalog->robots_.begin(), catalog->robots_.end(), [&](const Robot& o) { return o.name == name; })) {
      return InvalidInput(r.urdf.string() + ": a second robot named '" + name + "'");
    }
    catalog->robots_.push_back({name, *robot, std::move(profile).value()});
  }
  for (const fs::path& file : worlds) {
    auto world = LoadWorld(file, package_path, diagnostics);
    if (!world.ok()) return world.error();
    World w{file.stem().string(), std::make_shared<const sim::WorldModel>(std::move(world).value()), {}};
    if (std::any_of(catalog->worlds_.begin(), catalog->worlds_.end(), [&](const World& o) { return o.name == w.name; })) {
      return InvalidInput(file.string() + ": a second world named '" + w.name + "'");
    }
    if (w.model->task) w.tasks.push_back(WholeTask(*w.model));
    std::vector<fs::path> cards;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(file.parent_path() / "tasks", ec)) {
      if (entry.path().extension() == ".json") cards.push_back(entry.path());
    }
    std::sort(cards.begin(), cards.end());
    for (const fs::path& c : cards) {
      auto card = LoadTaskCard(c, *w.model);
      if (!card.ok()) return card.error();
      // A card may be the whole task in words (breakfast.json): it takes the whole task's place.
      auto same = std::find_if(w.tasks.begin(), w.tasks.end(), [&](const TaskCard& o) { return o.name == card->name; });
      if (same != w.tasks.end()) {
        *same = std::move(card).value();
      } else {
        w.tasks.push_back(std::move(card).value());
      }
    }
    catalog->worlds_.push_back(std::move(w));
  }
  return std::shared_ptr<const Catalog>(std::move(catalog));
}

Result<Catalog::Made> Catalog::Create(const std::string& robot, const std::string& world, const std::string& task) const {
  auto r = robot.empty() ? robots_.begin()
                         : std::find_if(robots_.begin(), robots_.end(), [&](const Robot& o) { return o.name == robot; });
  if (r == robots_.end()) return InvalidInput("robot: '" + robot + "' is not one of this server's (" + NamesOf(robots_) + ")");
  auto w = world.empty() ? worlds_.begin()
                         : std::find_if(worlds_.begin(), worlds_.end(), [&](const World& o) { return o.name == world; });
  if (w == worlds_.end()) return InvalidInput("world: '" + world + "' is not one of this server's (" + NamesOf(worlds_) + ")");
  TaskCard card;
  if (!task.empty() || !w->tasks.empty()) {
    auto t = task.empty() ? w->tasks.begin()
                          : std::find_if(w->tasks.begin(), w->tasks.end(), [&](const TaskCard& o) { return o.name == task; });
    if (t == w->tasks.end()) {
      return InvalidInput("task: '" + task + "' is not a task of the world '" + w->name + "' (" +
                          (w->tasks.empty() ? std::string("it has none") : NamesOf(w->tasks)) + ")");
    }
    card = *t;
  }
  auto session = Session::Create(r->model, r->profile, *w->model, options_);
  if (!session.ok()) return session.error();
  return Made{std::move(session).value(), std::move(card), r->name, w->name};
}

std::string Catalog::Json() const {
  json robots = json::array(), worlds = json::array();
  for (const Robot& r : robots_) robots.push_back({{"name", r.name}, {"dofs", r.model->num_dofs()}});
  for (const World& w : worlds_) {
    json tasks = json::array();
    for (const TaskCard& t : w.tasks) tasks.push_back({{"name", t.name}, {"title", t.title}, {"text", t.text}, {"objects", t.objects}});
    worlds.push_back({{"name", w.name}, {"tasks", tasks}});
  }
  return json{{"robots", robots}, {"worlds", worlds}}.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace deimos::session
