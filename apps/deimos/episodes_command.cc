// deimos episodes list|show|export|copy|replay|delete: the recorded episodes of an episode store.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <unistd.h>

#include "cli_common.h"
#include "deimos/common/transform.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/embody/profile.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/record/export.h"
#include "deimos/record/leaderboard.h"
#include "deimos/record/store.h"

namespace deimos::app {

namespace {

namespace fs = std::filesystem;

struct EpisodesArgs {
  std::string db = "episodes.db";
  std::string to;
  std::int64_t into = 0;
  std::int64_t id = 0;
  std::string format = "jsonl";
  fs::path out;
  bool links = false;
  bool all_tf = false;
  std::vector<std::int64_t> ids;  ///< export hdf5: more episodes into one file
  fs::path world;                 ///< replay: the world it was recorded in (default: the kitchen)
  int port = 8080;
  std::string task;        ///< list: only episodes with this task label
  bool complete = false;   ///< list: only complete episodes (not cut off)
  std::string outcome;     ///< list: only episodes with this outcome (success, unfinished, none)
};

// A progress bar on standard error when it is a terminal (long exports), nothing otherwise.
class Progress {
 public:
  explicit Progress(std::string what) : what_(std::move(what)), tty_(::isatty(2) != 0) {}
  ~Progress() {
    if (tty_ && shown_) std::fprintf(stderr, "\n");
  }
  void operator()(std::int64_t done, std::int64_t total) {
    if (!tty_ || total <= 0) return;
    const int width = 40;
    const int filled = static_cast<int>(width * std::min<std::int64_t>(done, total) / total);
    std::fprintf(stderr, "\r%s [%.*s%*s] %3d%%  %lld/%lld frames", what_.c_str(), filled,
                 "########################################", width - filled, "",
                 static_cast<int>(100 * std::min<std::int64_t>(done, total) / total), static_cast<long long>(done),
                 static_cast<long long>(total));
    shown_ = true;
  }

 private:
  std::string what_;
  bool tty_;
  bool shown_ = false;
};

// Link and tool poses of recorded frames by forward kinematics of the episode's robot.
class Kinematics {
 public:
  static Result<std::unique_ptr<Kinematics>> Load(const record::EpisodeInfo& e) {
    model::UrdfLoadOptions options;
    options.resolve_resources = false;
    Diagnostics d;
    auto r = model::LoadUrdfFile(e.robot_urdf, options, d);
    if (!r.ok()) return Error{r.error().code, "the robot's link poses need its URDF: " + r.error().message};
    auto k = std::unique_ptr<Kinematics>(new Kinematics());
    k->robot_ = *r;
    if (k->robot_->num_dofs() != static_cast<int>(e.dofs.size()) || k->robot_->num_links() != static_cast<int>(e.links.size())) {
      return InvalidInput(e.robot_urdf + " has changed since the recording (its DOFs or links differ)");
    }
    k->fk_ = std::make_unique<kinematics::KinematicsData>(*k->robot_);
    for (int l = 0; l < k->robot_->num_links(); ++l) k->parents_.push_back(k->robot_->link(l).parent_link);
    // The arms' tool centres, from the profile the episode was recorded with (if it is still there).
    if (!e.profile.empty() && fs::exists(e.profile)) {
      auto profile = embody::LoadProfile(e.profile, *k->robot_);
      if (profile.ok() && profile->arms.size() == e.arms.size()) {
        for (const auto& arm : profile->arms) {
          if (auto tip = k->robot_->FindLink(arm.tip)) k->tools_.push_back({*tip, arm.X_TC});
        }
        if (k->tools_.size() != e.arms.size()) k->tools_.clear();
      }
    }
    return k;
  }
  std::vector<record::Pose7> Links(const record::Frame& f) {
    Solve(f);
    std::vector<record::Pose7> out;
    for (int l = 0; l < robot_->num_links(); ++l) out.push_back(Pose(fk_->X_WL(l)));
    return out;
  }
  std::vector<record::Pose7> Tools(const record::Frame& f) {
    Solve(f);
    std::vector<record::Pose7> out;
    for (const auto& [link, X_TC] : tools_) out.push_back(Pose(fk_->X_WL(link) * X_TC));
    return out;
  }
  bool has_tools() const { return !tools_.empty(); }
  const std::vector<int>& parents() const { return parents_; }
  const model::RobotModel& robot() const { return *robot_; }

 private:
  Kinematics() = default;
  static record::Pose7 Pose(const RigidTransform& X) {
    const Eigen::Quaterniond q(X.linear());
    return {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()};
  }
  void Solve(const record::Frame& f) {
    if (solved_ == f.tick) return;
    const RigidTransform X_WB = MakeTransform(Eigen::Vector3d(f.base[0], f.base[1], f.base[2]), f.base[3], f.base[4], f.base[5], f.base[6]);
    kinematics::ForwardKinematics(*robot_, *fk_, f.q, X_WB);
    solved_ = f.tick;
  }
  std::shared_ptr<const model::RobotModel> robot_;
  std::unique_ptr<kinematics::KinematicsData> fk_;
  std::vector<int> parents_;
  std::vector<std::pair<int, RigidTransform>> tools_;
  std::int64_t solved_ = -1;
};

std::string Time(double t) {
  const std::time_t s = static_cast<std::time_t>(t);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&s));
  return buf;
}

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
  std::printf("%4s  %-19s  %8s  %7s  %6s  %9s  %-10s  %-16s  %-14s  %-10s  %s\n", "id", "started", "duration", "frames", "events", "size",
              "robot", "world", "task", "outcome", "player");
  for (const auto& e : *list) {
    if ((!args.task.empty() && e.task != args.task) || (args.complete && !e.complete)) continue;
    if (!args.outcome.empty() && e.outcome != (args.outcome == "none" ? "" : args.outcome)) continue;
    std::printf("%4lld  %-19s  %7.1fs  %7lld  %6lld  %7.1fMB  %-10s  %-16s  %-14s  %-10s  %s%s\n", static_cast<long long>(e.id),
                Time(e.started).c_str(), e.frames / std::max(1.0, e.rate), static_cast<long long>(e.frames),
                static_cast<long long>(e.events), store->Bytes(e.id) / 1e6, e.robot.c_str(), e.world.c_str(), e.task.c_str(),
                e.outcome.empty() ? "-" : e.outcome.c_str(), e.player.c_str(), e.complete ? "" : "  (cut off)");
  }
  return 0;
}

double Yaw(const record::Pose7& p) {
  return RpyFromRotation(MakeTransform(Eigen::Vector3d::Zero(), p[3], p[4], p[5], p[6]).linear())[2];
}

// "at (x, y), facing yaw°: the cup 0.56 m ahead, 0.01 m left, 0.98 m up"
std::string Stance(const record::Pose7& base, const record::Pose7& object, const std::string& name) {
  const record::Pose7 r = record::RelativePose(base, object);
  auto cm = [](double v) { return std::abs(v) < 0.005 ? 0.0 : v; };  // no "-0.00"
  char line[256];
  std::snprintf(line, sizeof line, "at (%.2f, %.2f), facing %.0f°: the %s %.2f m ahead, %.2f m %s, %.2f m up",
                cm(base[0]), cm(base[1]), cm(Yaw(base) * 180 / M_PI), name.c_str(), cm(r[0]), cm(std::abs(r[1])),
                cm(r[1]) >= 0 ? "left" : "right", cm(r[2]));
  return line;
}

int Leaderboard(const EpisodesArgs& args) {
  auto store = Open(args);
  if (!store) return 1;
  auto list = store->List();
  if (!list.ok()) return Fail(list.error());
  const std::vector<record::LeaderboardRow> rows = record::Leaderboard(*list, args.task);
  std::printf("%s: %zu players with a success judged by the simulation\n%4s  %-32s  %8s  %8s  %10s  %5s  %8s  %s\n", args.task.c_str(),
              rows.size(), "rank", "player", "time", "detaches", "collisions", "drops", "episode", "successes / attempts");
  int rank = 0;
  for (const record::LeaderboardRow& r : rows) {
    std::printf("%4d  %-32s  %7.1fs  %8d  %10d  %5d  %8lld  %d / %d\n", ++rank, r.player.empty() ? "(no name)" : r.player.c_str(),
                r.seconds, r.detaches, r.collisions, r.drops, static_cast<long long>(r.episode), r.successes, r.attempts);
  }
  return 0;
}

int Show(const EpisodesArgs& args) {
  auto store = Open(args);
  if (!store) return 1;
  auto e = store->Get(args.id);
  if (!e.ok()) return Fail(e.error());
  std::cout << "episode " << e->id << ": " << e->task << "\n  robot " << e->robot << " (" << e->robot_urdf << "), world "
            << e->world << (e->world_hash.empty() ? "" : " (" + e->world_file + ", " + e->world_hash + ")") << ", " << e->rate
            << " Hz, " << e->software << "\n  started " << Time(e->started) << ", "
            << e->frames << " frames (" << e->frames / std::max(1.0, e->rate) << " s), "
            << (e->complete ? "complete" : "cut off (the recording did not end cleanly)") << "\n";
  if (!e->calibration.empty()) std::cout << "  calibration " << e->calibration << "\n";
  if (!e->player.empty()) std::cout << "  player " << e->player << "\n";
  if (!e->outcome.empty()) std::cout << "  outcome " << e->outcome << (e->score.empty() ? "" : ", score " + e->score) << "\n";
  auto events = store->Events(args.id);
  if (!events.ok()) return Fail(events.error());
  for (const auto& ev : *events) {
    std::printf("  %9.3f  %-16s %s%s%s\n", ev.t, ev.kind.c_str(), ev.subject.c_str(), ev.other.empty() ? "" : " / ",
                ev.other.c_str());
  }
  // The pick-and-places: what was moved where, where the robot stood, how it was held.
  auto picks = record::ReadPickAndPlaces(*store, *e, *events);
  if (!picks.ok()) return Fail(picks.error());
  int k = 0;
  for (const record::PickAndPlace& p : *picks) {
    std::printf("  pick-and-place %d: %s from %s to %s, %s gripper\n", ++k, p.object.c_str(),
                p.from.empty() ? "(no surface)" : p.from.c_str(), p.to.empty() ? "(not set down)" : p.to.c_str(),
                p.gripper.c_str());
    std::printf("    %.2f s closing, %.2f grasped, %.2f lifted, %.2f lowering, %.2f set down, %.2f released, %.2f open\n",
                p.grasp_start, p.grasp, p.lift_off, p.place_start, p.set_down, p.release, p.release_end);
    std::printf("    stood %s\n", Stance(p.base_at_grasp, p.object_at_grasp, p.object).c_str());
    std::printf("    placed at (%.2f, %.2f, %.2f), the robot %s\n", p.object_placed[0], p.object_placed[1], p.object_placed[2],
                Stance(p.base_at_release, p.object_placed, p.object).c_str());
  }
  return 0;
}

int ExportNeemOrHdf5(const EpisodesArgs& args) {
  if (args.out.empty()) {
    std::cerr << "deimos episodes: --format " << args.format << " needs -o " << (args.format == "neem" ? "FOLDER" : "FILE.hdf5") << "\n";
    return 2;
  }
  auto store = Open(args);
  if (!store) return 1;
  std::vector<std::int64_t> ids = {args.id};
  ids.insert(ids.end(), args.ids.begin(), args.ids.end());
  auto e = store->Get(args.id);
  if (!e.ok()) return Fail(e.error());
  auto kin = Kinematics::Load(*e);
  if (!kin.ok()) return Fail(kin.error());
  Kinematics& k = **kin;
  record::ExportOptions options;
  options.software = std::string("deimos ") + DEIMOS_VERSION;
  options.link_poses = [&k](const record::Frame& f) { return k.Links(f); };
  options.link_parents = k.parents();
  if (k.has_tools()) options.tool_poses = [&k](const record::Frame& f) { return k.Tools(f); };
  if (args.all_tf) options.tf_distance = options.tf_angle = 0;
  if (args.format == "neem") {
    Progress progress("NEEM " + args.out.string());
    options.progress = [&progress](std::int64_t d, std::int64_t t) { progress(d, t); };
    auto summary = record::ExportNeem(*store, args.id, args.out, options);
    if (!summary.ok()) return Fail(summary.error());
    std::cout << "wrote the NEEM of episode " << args.id << " to " << args.out.string() << ": " << summary->tf_documents
              << " tf documents, " << summary->triples << " triples (" << summary->actions << " actions), "
              << summary->annotations << " annotations (mongorestore --db roslog)\n";
    return 0;
  }
  Progress progress("HDF5 " + args.out.string());
  options.progress = [&progress](std::int64_t d, std::int64_t t) { progress(d, t); };
  if (Status s = record::ExportHdf5(*store, ids, args.out, options); !s.ok()) return Fail(s.error());
  std::cout << "wrote " << ids.size() << " episode" << (ids.size() == 1 ? "" : "s") << " to " << args.out.string()
            << " (robomimic layout: data/demo_0" << (ids.size() > 1 ? " ..." : "") << ")\n";
  return 0;
}

int Export(const EpisodesArgs& args) {
  if (args.format == "neem" || args.format == "hdf5") return ExportNeemOrHdf5(args);
  if (args.format != "jsonl") {
    std::cerr << "deimos episodes: --format " << args.format << ": expected jsonl, neem or hdf5\n";
    return 2;
  }
  auto store = Open(args);
  if (!store) return 1;
  auto e = store->Get(args.id);
  if (!e.ok()) return Fail(e.error());
  // Link poses are not stored: they are derived from the configuration by forward kinematics.
  std::unique_ptr<Kinematics> kin;
  if (args.links) {
    auto k = Kinematics::Load(*e);
    if (!k.ok()) return Fail(k.error());
    kin = std::move(k).value();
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
  Progress progress("JSON lines");
  record::ExportOptions options;
  if (kin) options.link_poses = [&kin](const record::Frame& f) { return kin->Links(f); };
  if (!args.out.empty()) options.progress = [&](std::int64_t done, std::int64_t total) { progress(done, total); };
  if (Status written = record::ExportJsonLines(*store, args.id, out, options); !written.ok()) return Fail(written.error());
  return 0;
}

int Copy(const EpisodesArgs& args) {
  auto from = Open(args);
  if (!from) return 1;
  auto to = record::OpenStore(args.to);
  if (!to.ok()) return Fail(to.error());
  auto e = from->Get(args.id);
  if (!e.ok()) return Fail(e.error());
  // A new episode there, or (--into N) the rest of a cut-off one, as after a spill.
  Result<std::int64_t> id = args.into > 0 ? Result<std::int64_t>(args.into) : (*to)->BeginEpisode(*e);
  if (!id.ok()) return Fail(id.error());
  if (args.into > 0) {
    auto target = (*to)->Get(args.into);
    if (!target.ok()) return Fail(target.error());
    if (target->dofs != e->dofs || target->objects != e->objects || target->arms != e->arms) {
      std::cerr << "deimos episodes: episode " << args.into << " of " << (*to)->Where()
                << " has other DOFs, objects or arms than episode " << args.id << "\n";
      return 1;
    }
    if (target->complete) {
      std::cerr << "deimos episodes: episode " << args.into << " of " << (*to)->Where() << " is complete; --into adds to a cut-off one\n";
      return 1;
    }
    if (Status s = (*to)->Resume(args.into); !s.ok()) return Fail(s.error());
  }
  Progress progress("copy");
  auto done = record::AppendEpisode(*from, args.id, **to, *id, [&](std::int64_t n) { progress(n, e->frames); });
  if (!done.ok()) return Fail(done.error());
  if (e->complete) {
    if (Status s = (*to)->EndEpisode(*id, e->ended, e->outcome, e->score); !s.ok()) return Fail(s.error());
  }
  std::cout << "copied episode " << args.id << " (" << *done << " frames, " << e->events << " events) to "
            << (*to)->Where() << " as episode " << *id << "\n";
  return 0;
}

int Replay(const EpisodesArgs& args) {
  auto store = Open(args);
  if (!store) return 1;
  auto e = store->Get(args.id);
  if (!e.ok()) return Fail(e.error());
  // The robot and profile it was recorded with, if they are still there; the world given (or the kitchen).
  const fs::path robot = fs::exists(e->robot_urdf) ? fs::path(e->robot_urdf) : fs::path();
  const fs::path profile = fs::exists(e->profile) ? fs::path(e->profile) : fs::path();
  store.reset();
  return ServeReplay(args.db, args.id, robot, profile, args.world, args.port);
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
  cmd->add_option("--db", args->db, "the episode store: a SQLite file (default: episodes.db) or postgresql://...");
  CLI::App* list = cmd->add_subcommand("list", "every episode: when, how long, frames, events, size, task");
  list->add_option("--task", args->task, "only the episodes with this task label");
  list->add_flag("--complete", args->complete, "only complete episodes (not cut off)");
  list->add_option("--outcome", args->outcome, "only the episodes whose task attempt ended so (judged by the simulation)")
      ->check(CLI::IsMember({"success", "unfinished", "none"}));
  list->callback([args] { throw ExitCode{List(*args)}; });
  CLI::App* board = cmd->add_subcommand("leaderboard", "a task's leaderboard: per pseudonym, the fastest success");
  board->add_option("--task", args->task, "the task (an episode's task label, e.g. breakfast)")->required();
  board->callback([args] { throw ExitCode{Leaderboard(*args)}; });
  CLI::App* show = cmd->add_subcommand("show", "one episode's metadata and events");
  show->add_option("id", args->id, "episode id")->required();
  show->callback([args] { throw ExitCode{Show(*args)}; });
  CLI::App* exp = cmd->add_subcommand("export", "one episode as JSON lines (episode, events, frames, then its pick-and-places)");
  exp->add_option("id", args->id, "episode id")->required();
  exp->add_option("--format", args->format,
                  "jsonl (default), neem (a KnowRob NEEM folder: tf, SOMA/DUL triples, annotations, meta.json) or "
                  "hdf5 (robomimic layout)");
  exp->add_option("-o,--output", args->out, "file or folder to write (jsonl: default standard output)");
  exp->add_option("--and", args->ids, "hdf5: more episodes into the same file (demo_1, demo_2, ...)");
  exp->add_flag("--links", args->links, "jsonl: add every robot link's world pose to each frame (derived by forward kinematics)");
  exp->add_flag("--every-tf", args->all_tf, "neem: log every link every frame (default: only when it moved 1 mm or 0.001 rad)");
  exp->callback([args] { throw ExitCode{Export(*args)}; });
  CLI::App* copy = cmd->add_subcommand("copy", "copy one episode into another store (a spill file back into PostgreSQL)");
  copy->add_option("id", args->id, "episode id")->required();
  copy->add_option("--to", args->to, "the SQLite file or postgresql://... database to copy into")->required();
  copy->add_option("--into", args->into, "add to this cut-off episode there instead of making a new one (a spill file's rest)");
  copy->callback([args] { throw ExitCode{Copy(*args)}; });
  CLI::App* rep = cmd->add_subcommand("replay", "serve an episode's replay page (timeline, play, speed, plots) in the browser");
  rep->add_option("id", args->id, "episode id")->required();
  rep->add_option("--world", args->world, "the world it was recorded in (default: the project's kitchen)");
  rep->add_option("--port", args->port, "HTTP port (default 8080)");
  rep->callback([args] { throw ExitCode{Replay(*args)}; });
  CLI::App* del = cmd->add_subcommand("delete", "remove one episode");
  del->add_option("id", args->id, "episode id")->required();
  del->callback([args] { throw ExitCode{Delete(*args)}; });
}

}  // namespace deimos::app
