#include "deimos/learn/learner.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <variant>

#include "deimos/record/pick_and_place.h"
#include "deimos/sim/world.h"

namespace deimos::learn {

namespace {

RigidTransform ToTransform(const record::Pose7& p) {
  return MakeTransform(Eigen::Vector3d(p[0], p[1], p[2]), p[3], p[4], p[5], p[6]);
}

RigidTransform InputPose(const std::vector<double>& v, size_t at) {
  return MakeTransform(Eigen::Vector3d(v[at], v[at + 1], v[at + 2]), v[at + 3], v[at + 4], v[at + 5], v[at + 6]);
}

Planar ToPlanar(const RigidTransform& X) { return {X.translation().x(), X.translation().y(), YawOf(X)}; }

}  // namespace

RigidTransform EdgeFrame(const sim::Surface& surface, const Eigen::Vector3d& p_W) {
  const Eigen::Vector3d p_F = surface.X_WF.inverse() * p_W;
  return YawFrame(surface.X_WF * Eigen::Vector3d(0, p_F.y(), 0), YawOf(surface.X_WF));
}

namespace {

// The frame at or just before time t.
const record::Frame& At(const std::vector<record::Frame>& frames, double t) {
  auto it = std::upper_bound(frames.begin(), frames.end(), t, [](double v, const record::Frame& f) { return v < f.t; });
  if (it != frames.begin()) --it;
  return *it;
}

}  // namespace

Result<LearnWorld> LoadLearnWorld(const std::filesystem::path& file, const std::vector<std::filesystem::path>& package_path) {
  Diagnostics diagnostics;
  auto w = sim::LoadWorld(file, package_path, diagnostics);
  if (!w.ok()) return w.error();
  if (!w->task) return InvalidInput(file.string() + ": the world has no task (docs/worlds.md)");
  return LearnWorld{w->name, w->content_hash, *w->task, w->X_WB_start};
}

namespace {

std::vector<record::EpisodeInfo> Select(const std::vector<record::EpisodeInfo>& listed, const Selection& selection) {
  std::vector<record::EpisodeInfo> episodes;
  for (const record::EpisodeInfo& e : listed) {
    if (!selection.ids.empty()) {
      if (std::find(selection.ids.begin(), selection.ids.end(), e.id) != selection.ids.end()) episodes.push_back(e);
    } else if (e.complete && (selection.task.empty() || e.task == selection.task)) {
      episodes.push_back(e);
    }
  }
  return episodes;
}

// The world each episode is judged in (LearnOptions::other_worlds), each world file loaded once.
class Worlds {
 public:
  explicit Worlds(const LearnOptions& o) : o_(o), given_{o.world_name, o.world_hash, o.task, o.X_WS} {}

  // The world of `e`, or why it is left out.
  std::variant<const LearnWorld*, std::string> Of(const record::EpisodeInfo& e) {
    if (o_.world_hash.empty() || e.world_hash == o_.world_hash) return &given_;
    // An episode of schema 2 and before says only its world's name.
    if (e.world_hash.empty() && e.world == o_.world_name) return &given_;
    const std::string where = "recorded in " + e.world;
    switch (o_.other_worlds) {
      case OtherWorlds::kGiven: return &given_;
      case OtherWorlds::kLeaveOut: return where + " (not the given world)";
      case OtherWorlds::kOwn: break;
    }
    if (e.world_file.empty()) return where + ", before episodes said their world's file (give it as the world)";
    auto [it, added] = loaded_.try_emplace(e.world_file + "\n" + e.world_hash);
    if (added) {
      auto w = LoadLearnWorld(e.world_file, o_.package_path);
      if (!w.ok()) {
        it->second = where + ", whose world file cannot be read (" + w.error().message + ")";
      } else if (w->hash != e.world_hash) {
        it->second = where + ", whose world file " + e.world_file + " has changed since";
      } else {
        it->second = std::move(w).value();
      }
    }
    if (auto* why = std::get_if<std::string>(&it->second)) return *why;
    return &std::get<LearnWorld>(it->second);
  }

 private:
  const LearnOptions& o_;
  LearnWorld given_;
  std::map<std::string, std::variant<LearnWorld, std::string>> loaded_;
};

// Why a pick-and-place is no demonstration of `world`'s task, or nullopt when it is one.
std::optional<std::string> Rejected(const record::PickAndPlace& p, const std::vector<record::EventRecord>& events,
                                    const LearnWorld& world, const LearnOptions& options, int arm) {
  const sim::Placement* target = world.task.PlaceOf(p.object);
  if (!target) return "not a task object";
  if (arm < 0) return "unknown arm";
  const double end = p.release_end > 0 ? p.release_end : p.release;
  // A gripper that detached on the way and was attached again before the release made a
  // demonstration all the same: the robot's recorded motion is what its arm did (it held still
  // while detached), and the grasp and the release, which the skill learns from, were made on
  // the person's hand. Detached at the release, the person let go of an object where the robot
  // was not.
  bool dropped = false, detached = false, diverged = false;
  for (const record::EventRecord& ev : events) {
    if ((ev.kind == "detached" || ev.kind == "reattached") && ev.subject == p.gripper && ev.t <= p.release) {
      detached = ev.kind == "detached";
    }
    if (ev.t < p.grasp || ev.t > end + 1.0) continue;
    if ((ev.kind == "dropped" || ev.kind == "fell_to_floor") && ev.subject == p.object) dropped = true;
    diverged |= ev.kind == "physics_recovered" && ev.subject == p.object;  // (the fastest object: the one it was about)
  }
  if (diverged) return "physics diverged";
  if (p.release < 0 || p.set_down < 0) return "never placed";
  if (dropped) return "dropped";
  if (detached && !options.hands_only) return "released detached";
  if (p.to != world.task.to.link) return "placed elsewhere";
  const Eigen::Vector2d placed(p.object_placed[0], p.object_placed[1]);
  if ((placed - world.task.X_WO(*target).translation().head<2>()).norm() > options.max_place_error) {
    return "placed away from its target";
  }
  return std::nullopt;
}

// One episode's frames as learning reads them: the robot's configuration in the model's DOF
// order, its base and tool (or the person's head and hand, hands-only).
class EpisodeView {
 public:
  EpisodeView(const record::EpisodeInfo& e, const std::vector<record::Frame>& frames, const LearnOptions& o,
              const LearnWorld& world, kinematics::KinematicsData& fk)
      : e_(e), frames_(frames), o_(o), kin_(o.kinematics), world_(world), fk_(fk), dof_of_(kin_.robot->num_dofs(), -1) {
    for (int d = 0; d < kin_.robot->num_dofs(); ++d) {
      auto it = std::find(e.dofs.begin(), e.dofs.end(), kin_.robot->dofs()[d].name);
      if (it != e.dofs.end()) dof_of_[d] = static_cast<int>(it - e.dofs.begin());
    }
  }

  std::vector<double> Q(const record::Frame& f) const {
    std::vector<double> q(kin_.robot->num_dofs(), 0.0);
    for (int d = 0; d < kin_.robot->num_dofs(); ++d) {
      if (dof_of_[d] >= 0 && dof_of_[d] < static_cast<int>(f.q.size())) q[d] = f.q[dof_of_[d]];
    }
    return q;
  }
  RigidTransform Base(const record::Frame& f) const {
    if (!o_.hands_only) return ToTransform(f.base);
    const RigidTransform X_WH = world_.X_WS * InputPose(f.input, 0);
    const double yaw = YawOf(X_WH);
    Eigen::Vector3d feet = X_WH.translation() - o_.hands.feet_offset * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
    feet.z() = ToTransform(f.base).translation().z();
    return YawFrame(feet, yaw);
  }
  RigidTransform Tool(const record::Frame& f, int arm) const {
    if (o_.hands_only) {
      const size_t at = 7 + 15 * static_cast<size_t>(kin_.arms[arm].hand) + 1;  // that controller's grip pose
      return RigidTransform(world_.X_WS * InputPose(f.input, at) * o_.hands.X_GC);
    }
    kinematics::ForwardKinematics(*kin_.robot, fk_, Q(f), ToTransform(f.base));
    return RigidTransform(fk_.X_WL(kin_.arms[arm].tip_link) * kin_.arms[arm].X_TC);
  }
  double Torso(const record::Frame& f) const { return kin_.torso_dof >= 0 ? Q(f)[kin_.torso_dof] : 0.0; }

  // The grasp and the place a pick-and-place demonstrates.
  std::pair<GraspCandidate, PlaceCandidate> Candidates(const record::PickAndPlace& p, int arm) const {
    const sim::Task& task = world_.task;
    const sim::Placement& target = *task.PlaceOf(p.object);
    const record::Frame& fg = At(frames_, p.grasp);
    const RigidTransform X_WO = ToTransform(p.object_at_grasp);
    const RigidTransform X_WOp = YawFrame(X_WO.translation(), target.upright ? YawOf(task.from.X_WF) : YawOf(X_WO));
    GraspCandidate g;
    g.base = ToPlanar(EdgeFrame(task.from, X_WO.translation()).inverse() * Base(fg));
    g.torso = Torso(fg);
    g.arm = p.gripper;
    g.X_OC = X_WOp.inverse() * Tool(fg, arm);
    g.episode = e_.id;
    // Approach: how the tool came in over the last 0.6 s before the gripper closed.
    const double t_close = p.grasp_start > 0 ? p.grasp_start : p.grasp;
    const Eigen::Vector3d a0 = Tool(At(frames_, t_close - 0.6), arm).translation(), a1 = Tool(At(frames_, t_close), arm).translation();
    if ((a1 - a0).norm() > 0.02) g.approach = (X_WOp.linear().transpose() * (a1 - a0)).normalized();
    // Lift: how high the object went before the carry, bounded to what a table allows.
    double top = X_WO.translation().z();
    const double carry_end = p.place_start > 0 ? p.place_start : p.release;
    const int oi = static_cast<int>(std::find(e_.objects.begin(), e_.objects.end(), p.object) - e_.objects.begin());
    for (const record::Frame& f : frames_) {
      if (f.t < p.grasp || f.t > carry_end) continue;
      if (oi < static_cast<int>(f.objects.size())) top = std::max(top, f.objects[oi][2]);
    }
    g.lift = std::clamp(top - X_WO.translation().z(), 0.05, 0.20);
    g.surface = task.from.X_WF.translation().z();
    const RigidTransform X_WO_placed = ToTransform(p.object_placed);
    const record::Frame& fr = At(frames_, p.release);
    PlaceCandidate pc;
    pc.base = ToPlanar(EdgeFrame(task.to, X_WO_placed.translation()).inverse() * Base(fr));
    pc.torso = Torso(fr);
    pc.arm = p.gripper;
    pc.error = (X_WO_placed.translation().head<2>() - task.X_WO(target).translation().head<2>()).norm();
    pc.surface = task.to.X_WF.translation().z();
    pc.episode = e_.id;
    return {g, pc};
  }

 private:
  const record::EpisodeInfo& e_;
  const std::vector<record::Frame>& frames_;
  const LearnOptions& o_;
  const RobotKinematics& kin_;
  const LearnWorld& world_;
  kinematics::KinematicsData& fk_;
  std::vector<int> dof_of_;
};

ObjectSkill& SkillOf(SkillModel& model, const std::string& object, bool lying) {
  for (ObjectSkill& s : model.objects) {
    if (s.object == object) return s;
  }
  model.objects.push_back({});
  model.objects.back().object = object;
  model.objects.back().lying = lying;
  return model.objects.back();
}

}  // namespace

Result<SkillModel> Learn(record::EpisodeStore& store, const Selection& selection, const LearnOptions& options) {
  auto listed = store.List();
  if (!listed.ok()) return listed.error();
  const std::vector<record::EpisodeInfo> episodes = Select(*listed, selection);
  if (episodes.empty()) return NotFound(store.Where() + ": no episode matches the selection");
  const RobotKinematics& kin = options.kinematics;
  if (!kin.robot) return InvalidInput("Learn: no robot given");
  SkillModel model;
  model.robot = kin.robot->name();
  model.source = options.hands_only ? "hands-only" : "embodied";
  LearnReport& report = model.report;
  kinematics::KinematicsData fk(*kin.robot);
  std::map<std::string, int> kept;  // per object, for per_object
  Worlds worlds(options);
  for (const record::EpisodeInfo& e : episodes) {
    if (e.robot != kin.robot->name()) {
      return InvalidInput("episode " + std::to_string(e.id) + " was recorded with robot '" + e.robot +
                          "', not '" + kin.robot->name() + "'");
    }
    ++report.episodes;
    const auto world_or = worlds.Of(e);
    if (const auto* why = std::get_if<std::string>(&world_or)) {
      ++report.episodes_left_out[*why];
      continue;
    }
    const LearnWorld& world = *std::get<const LearnWorld*>(world_or);
    ++report.worlds[world.name.empty() ? e.world : world.name];
    auto events = store.Events(e.id);
    if (!events.ok()) return events.error();
    auto frames = store.Frames(e.id);
    if (!frames.ok()) return frames.error();
    if (frames->empty()) continue;
    if (options.hands_only && std::any_of(frames->begin(), frames->end(), [](const record::Frame& f) { return f.input.size() < 37; })) {
      ++report.rejected["no operator input (hands-only needs the person's head and hands)"];
      continue;
    }
    const EpisodeView view(e, *frames, options, world, fk);
    const std::vector<record::PickAndPlace> found = record::FindPickAndPlaces(e, *events, *frames);
    if (found.empty()) ++report.episodes_left_out[kNothingGrasped];
    for (const record::PickAndPlace& p : found) {
      ++report.pick_and_places;
      int arm = -1;
      for (size_t a = 0; a < kin.arms.size(); ++a) {
        if (kin.arms[a].name == p.gripper) arm = static_cast<int>(a);
      }
      std::optional<std::string> why = Rejected(p, *events, world, options, arm);
      if (!why && options.per_object > 0 && kept[p.object] >= options.per_object) why = "beyond the per-object limit";
      if (why) {
        ++report.rejected[*why];
        continue;
      }
      auto [grasp, place] = view.Candidates(p, arm);
      ObjectSkill& skill = SkillOf(model, p.object, !world.task.PlaceOf(p.object)->upright);
      skill.grasps.push_back(grasp);
      skill.places.push_back(place);
      ++kept[p.object];
      ++report.accepted;
    }
  }
  for (ObjectSkill& s : model.objects) {
    std::vector<Planar> gb, pb;
    for (const GraspCandidate& g : s.grasps) gb.push_back(g.base);
    for (const PlaceCandidate& p : s.places) pb.push_back(p.base);
    s.grasp_base = Fit(gb);
    s.place_base = Fit(pb);
  }
  std::sort(model.objects.begin(), model.objects.end(), [](const ObjectSkill& a, const ObjectSkill& b) { return a.object < b.object; });
  return model;
}

}  // namespace deimos::learn
