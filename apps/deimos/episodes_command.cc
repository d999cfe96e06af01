// deimos episodes list|show|export|delete: the recorded episodes of an episode file.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>

#include "cli_common.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/record/store.h"

namespace deimos::app {

namespace {

namespace fs = std::filesystem;

struct EpisodesArgs {
  std::string db = "episodes.db";
  std::string to;
  std::int64_t id = 0;
  std::string format = "jsonl";
  fs::path out;
  bool links = false;
};

std::string Time(double t) {
  const std::time_t s = static_cast<std::time_t>(t);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&s));
  return buf;
}

Json PoseJson(const record::Pose7& p) { return Json::array({p[0], p[1], p[2], p[3], p[4], p[5], p[6]}); }

Result<std::unique_ptr<record::EpisodeStore>> OpenDb(const std::string& where) {
  if (!record::IsDatabaseUrl(where) && !fs::exists(where)) return NotFound(where + ": no such episode file");
  return record::OpenStore(where);
}

// The store, or the error printed (nullptr).
std::unique_ptr<record::EpisodeStore> Open(const EpisodesArgs& args) {
  auto store = OpenDb(args.db);
  if (!store.ok()) {
    std::cerr << "deimos episodes: " << store.error().message << "\n";
    return nullptr;
  }
  return std::move(store).value();
}

int Fail(const Error& e) {
  std::cerr << "deimos episodes: " << e.message << "\n";
  return 1;
}

int List(const EpisodesArgs& args) {
  auto store = Open(args);
  if (!store) return 1;
  auto list = store->List();
  if (!list.ok()) {
    std::cerr << "deimos episodes: " << list.error().message << "\n";
    return 1;
  }
  std::printf("%4s  %-19s  %8s  %7s  %6s  %9s  %-10s  %-16s  %s\n", "id", "started", "duration", "frames", "events", "size", "robot",
              "world", "task");
  for (const auto& e : *list) {
    std::printf("%4lld  %-19s  %7.1fs  %7lld  %6lld  %7.1fMB  %-10s  %-16s  %s%s\n", static_cast<long long>(e.id), Time(e.started).c_str(),
                e.frames / std::max(1.0, e.rate), static_cast<long long>(e.frames), static_cast<long long>(e.events),
                store->Bytes(e.id) / 1e6, e.robot.c_str(), e.world.c_str(), e.task.c_str(), e.complete ? "" : "  (cut off)");
  }
  return 0;
}

int Show(const EpisodesArgs& args) {
  auto store = Open(args);
  if (!store) return 1;
  auto e = store->Get(args.id);
  if (!e.ok()) {
    std::cerr << "deimos episodes: " << record::Redacted(args.db) << ": " << e.error().message << "\n";
    return 1;
  }
  std::cout << "episode " << e->id << ": " << e->task << "\n  robot " << e->robot << " (" << e->robot_urdf << "), world "
            << e->world << ", " << e->rate << " Hz, " << e->software << "\n  started " << Time(e->started) << ", "
            << e->frames << " frames (" << e->frames / std::max(1.0, e->rate) << " s), "
            << (e->complete ? "complete" : "cut off (the recording did not end cleanly)") << "\n";
  if (!e->calibration.empty()) std::cout << "  calibration " << e->calibration << "\n";
  auto events = store->Events(args.id);
  if (events.ok()) {
    for (const auto& ev : *events) {
      std::printf("  %9.3f  %-16s %s%s%s\n", ev.t, ev.kind.c_str(), ev.subject.c_str(), ev.other.empty() ? "" : " / ",
                  ev.other.c_str());
    }
  }
  return 0;
}

int Export(const EpisodesArgs& args) {
  if (args.format != "jsonl") {
    std::cerr << "deimos episodes: --format " << args.format << ": only jsonl is built so far (KnowRob NEEM and HDF5 are not)\n";
    return 2;
  }
  auto store = Open(args);
  if (!store) return 1;
  auto e = store->Get(args.id);
  if (!e.ok()) {
    std::cerr << "deimos episodes: " << record::Redacted(args.db) << ": " << e.error().message << "\n";
    return 1;
  }
  // Link poses are not stored: they are derived from the configuration by forward kinematics.
  std::shared_ptr<const model::RobotModel> robot;
  if (args.links) {
    model::UrdfLoadOptions options;
    options.resolve_resources = false;
    Diagnostics d;
    auto r = model::LoadUrdfFile(e->robot_urdf, options, d);
    if (!r.ok()) {
      std::cerr << "deimos episodes: --links needs the robot: " << r.error().message << "\n";
      return 1;
    }
    robot = *r;
    if (robot->num_dofs() != static_cast<int>(e->dofs.size())) {
      std::cerr << "deimos episodes: " << e->robot_urdf << " has changed since the recording (DOFs differ)\n";
      return 1;
    }
  }
  std::ofstream file;
  if (!args.out.empty()) {
    file.open(args.out);
    if (!file) {
      std::cerr << "deimos episodes: cannot write " << args.out << "\n";
      return 1;
    }
  }
  std::ostream& out = args.out.empty() ? std::cout : file;
  Json meta = {{"type", "episode"}, {"id", e->id},       {"task", e->task},   {"robot", e->robot},     {"world", e->world},
               {"rate", e->rate},   {"started", e->started}, {"complete", e->complete}, {"dofs", e->dofs},
               {"objects", e->objects}, {"arms", e->arms}, {"furniture_dofs", e->furniture_dofs}, {"links", e->links}};
  out << meta.dump() << "\n";
  auto events = store->Events(args.id);
  if (!events.ok()) {
    std::cerr << "deimos episodes: " << events.error().message << "\n";
    return 1;
  }
  for (const auto& ev : *events) {
    Json j = {{"type", "event"}, {"t", ev.t}, {"kind", ev.kind}, {"subject", ev.subject}, {"other", ev.other}, {"value", ev.value}};
    out << j.dump() << "\n";
  }
  std::unique_ptr<kinematics::KinematicsData> fk = robot ? std::make_unique<kinematics::KinematicsData>(*robot) : nullptr;
  for (std::int64_t first = 0;; first += 1000) {  // in chunks: episodes can be long
    auto frames = store->Frames(args.id, first, first + 999);
    if (!frames.ok()) {
      std::cerr << "deimos episodes: " << frames.error().message << "\n";
      return 1;
    }
    if (frames->empty() && first > e->frames + 1000) break;
    for (const auto& f : *frames) {
      Json objects = Json::object();
      for (size_t o = 0; o < f.objects.size() && o < e->objects.size(); ++o) objects[e->objects[o]] = PoseJson(f.objects[o]);
      Json arms = Json::object();
      for (size_t a = 0; a < f.arms.size() && a < e->arms.size(); ++a) {
        const auto& arm = f.arms[a];
        arms[e->arms[a]] = {{"attached", arm.attached}, {"error", arm.error}, {"target", PoseJson(arm.target)},
                            {"gripper", arm.gripper},
                            {"holding", arm.holding >= 0 && arm.holding < static_cast<int>(e->objects.size()) ? Json(e->objects[arm.holding]) : Json()}};
      }
      Json j = {{"type", "frame"}, {"tick", f.tick}, {"t", f.t}, {"base", PoseJson(f.base)}, {"q", f.q},
                {"objects", objects}, {"furniture_q", f.furniture_q}, {"arms", arms}, {"input", f.input}};
      if (fk) {
        const RigidTransform X_WB = MakeTransform(Eigen::Vector3d(f.base[0], f.base[1], f.base[2]), f.base[3], f.base[4], f.base[5], f.base[6]);
        kinematics::ForwardKinematics(*robot, *fk, f.q, X_WB);
        Json links = Json::object();
        for (int l = 0; l < robot->num_links(); ++l) {
          const RigidTransform& X = fk->X_WL(l);
          const Eigen::Quaterniond q(X.linear());
          links[robot->link(l).name] = {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()};
        }
        j["links"] = links;
      }
      out << j.dump() << "\n";
    }
    if (frames->empty() || static_cast<std::int64_t>(frames->size()) < 1) {
      if (first > e->frames) break;
    }
  }
  return 0;
}

int Delete(const EpisodesArgs& args) {
  auto store = Open(args);
  if (!store) return 1;
  if (Status s = store->Delete(args.id); !s.ok()) {
    std::cerr << "deimos episodes: " << s.error().message << "\n";
    return 1;
  }
  std::cout << "deleted episode " << args.id << "\n";
  return 0;
}

}  // namespace

void AddEpisodesCommand(CLI::App& app) {
  auto args = std::make_shared<EpisodesArgs>();
  CLI::App* cmd = app.add_subcommand("episodes", "The recorded episodes of an episode file (docs/recording.md)");
  cmd->require_subcommand(1);
  cmd->add_option("--db", args->db, "the episode file (default: episodes.db)");
  CLI::App* list = cmd->add_subcommand("list", "every episode: when, how long, frames, events, size, task");
  list->callback([args] { throw ExitCode{List(*args)}; });
  CLI::App* show = cmd->add_subcommand("show", "one episode's metadata and events");
  show->add_option("id", args->id, "episode id")->required();
  show->callback([args] { throw ExitCode{Show(*args)}; });
  CLI::App* exp = cmd->add_subcommand("export", "one episode as JSON lines (episode, events, then frames)");
  exp->add_option("id", args->id, "episode id")->required();
  exp->add_option("--format", args->format, "jsonl (KnowRob NEEM and HDF5 are not built yet)");
  exp->add_option("-o,--output", args->out, "file to write (default: standard output)");
  exp->add_flag("--links", args->links, "add every robot link's world pose to each frame (derived by forward kinematics)");
  exp->callback([args] { throw ExitCode{Export(*args)}; });
  CLI::App* del = cmd->add_subcommand("delete", "remove one episode");
  del->add_option("id", args->id, "episode id")->required();
  del->callback([args] { throw ExitCode{Delete(*args)}; });
}

}  // namespace deimos::app
