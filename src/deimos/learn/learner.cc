#include "deimos/learn/learner.h"

#include <algorithm>
#include <cmath>

#include "deimos/record/pick_and_place.h"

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

Result<SkillModel> Learn(record::EpisodeStore& store, const Selection& selection, const LearnOptions& options) {
  auto listed = store.List();
  if (!listed.ok()) return listed.error();
  std::vector<record::EpisodeInfo> episodes;
  for (const record::EpisodeInfo& e : *listed) {
    if (!selection.ids.empty()) {
      if (std::find(selection.ids.begin(), selection.ids.end(), e.id) != selection.ids.end()) episodes.push_back(e);
    } else if (e.complete && (selection.task.empty() || e.task == selection.task)) {
      episodes.push_back(e);
    }
  }
  if (episodes.empty()) return NotFound(store.Where() + ": no episode matches the selection");
  const RobotKinematics& kin = options.kinematics;
  if (!kin.robot) return InvalidInput("Learn: no robot given");
  SkillModel model;
  model.robot = kin.robot->name();
  model.source = options.hands_only ? "hands-only" : "embodied";
  LearnReport& report = model.report;
  kinematics::KinematicsData fk(*kin.robot);
  std::map<std::string, int> kept;  // per object, for per_object
  for (const record::EpisodeInfo& e : episodes) {
    if (e.robot != kin.robot->name()) {
      return InvalidInput("episode " + std::to_string(e.id) + " was recorded with robot '" + e.robot +
                          "', not '" + kin.robot->name() + "'");
    }
    auto events = store.Events(e.id);
    if (!events.ok()) return events.error();
    auto frames = store.Frames(e.id);
    if (!frames.ok()) return frames.error();
    ++report.episodes;
    if (frames->empty()) continue;
    if (options.hands_only && std::any_of(frames->begin(), frames->end(), [](const record::Frame& f) { return f.input.size() < 37; })) {
      ++report.rejected["no operator input (hands-only needs the person's head and hands)"];
      continue;
    }
    // The robot's DOFs as recorded, mapped to the model's.
    std::vector<int> dof_of(kin.robot->num_dofs(), -1);
    for (int d = 0; d < kin.robot->num_dofs(); ++d) {
      auto it = std::find(e.dofs.begin(), e.dofs.end(), kin.robot->dofs()[d].name);
      if (it != e.dofs.end()) dof_of[d] = static_cast<int>(it - e.dofs.begin());
    }
    auto model_q = [&](const record::Frame& f) {
      std::vector<double> q(kin.robot->num_dofs(), 0.0);
      for (int d = 0; d < kin.robot->num_dofs(); ++d) {
        if (dof_of[d] >= 0 && dof_of[d] < static_cast<int>(f.q.size())) q[d] = f.q[dof_of[d]];
      }
      return q;
    };
    const std::vector<record::PickAndPlace> pps = record::FindPickAndPlaces(e, *events, *frames);
    for (const record::PickAndPlace& p : pps) {
      ++report.pick_and_places;
      auto reject = [&](const std::string& why) { ++report.rejected[why]; };
      const sim::Placement* target = options.task.PlaceOf(p.object);
      if (!target) {
        reject("not a task object");
        continue;
      }
      int arm = -1;
      for (size_t a = 0; a < kin.arms.size(); ++a) {
        if (kin.arms[a].name == p.gripper) arm = static_cast<int>(a);
      }
      if (arm < 0) {
        reject("unknown arm");
        continue;
      }
      const double end = p.release_end > 0 ? p.release_end : p.release;
      bool dropped = false, detached = false;
      for (const record::EventRecord& ev : *events) {
        if (ev.t < p.grasp || ev.t > end + 1.0) continue;
        if ((ev.kind == "dropped" || ev.kind == "fell_to_floor") && ev.subject == p.object) dropped = true;
        if (ev.kind == "detached" && ev.subject == p.gripper && ev.t <= p.release) detached = true;
      }
      if (p.release < 0 || p.set_down < 0) {
        reject("never placed");
        continue;
      }
      if (dropped) {
        reject("dropped");
        continue;
      }
      if (detached && !options.hands_only) {
        reject("detached mid-way");
        continue;
      }
      if (p.to != options.task.to.link) {
        reject("placed elsewhere");
        continue;
      }
      const RigidTransform X_WO_target = options.task.X_WO(*target);
      const RigidTransform X_WO_placed = ToTransform(p.object_placed);
      const double error = (X_WO_placed.translation().head<2>() - X_WO_target.translation().head<2>()).norm();
      if (error > options.max_place_error) {
        reject("placed away from its target");
        continue;
      }
      if (options.per_object > 0 && kept[p.object] >= options.per_object) {
        reject("beyond the per-object limit");
        continue;
      }
      // Base and tool at a time, from the robot (embodied) or from the person's head and hand.
      auto base_at = [&](const record::Frame& f) {
        if (!options.hands_only) return ToTransform(f.base);
        const RigidTransform X_WH = options.X_WS * InputPose(f.input, 0);
        const double yaw = YawOf(X_WH);
        Eigen::Vector3d feet = X_WH.translation() - options.hands.feet_offset * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
        feet.z() = ToTransform(f.base).translation().z();
        return YawFrame(feet, yaw);
      };
      auto tool_at = [&](const record::Frame& f) {
        if (options.hands_only) {
          const size_t at = 7 + 15 * static_cast<size_t>(kin.arms[arm].hand) + 1;  // that controller's grip pose
          return RigidTransform(options.X_WS * InputPose(f.input, at) * options.hands.X_GC);
        }
        kinematics::ForwardKinematics(*kin.robot, fk, model_q(f), ToTransform(f.base));
        return RigidTransform(fk.X_WL(kin.arms[arm].tip_link) * kin.arms[arm].X_TC);
      };
      const record::Frame& fg = At(*frames, p.grasp);
      const RigidTransform X_WO = ToTransform(p.object_at_grasp);
      const bool lying = !target->upright;
      const RigidTransform X_WOp = YawFrame(X_WO.translation(), lying ? YawOf(X_WO) : YawOf(options.task.from.X_WF));
      GraspCandidate g;
      g.base = ToPlanar(EdgeFrame(options.task.from, X_WO.translation()).inverse() * base_at(fg));
      g.torso = kin.torso_dof >= 0 ? model_q(fg)[kin.torso_dof] : 0.0;
      g.arm = p.gripper;
      g.X_OC = X_WOp.inverse() * tool_at(fg);
      g.episode = e.id;
      // Approach: how the tool came in over the last 0.6 s before the gripper closed.
      const double t_close = p.grasp_start > 0 ? p.grasp_start : p.grasp;
      const Eigen::Vector3d a0 = tool_at(At(*frames, t_close - 0.6)).translation(), a1 = tool_at(At(*frames, t_close)).translation();
      if ((a1 - a0).norm() > 0.02) g.approach = (X_WOp.linear().transpose() * (a1 - a0)).normalized();
      // Lift: how high the object went before the carry, bounded to what a table allows.
      double top = X_WO.translation().z();
      const double carry_end = p.place_start > 0 ? p.place_start : p.release;
      for (const record::Frame& f : *frames) {
        if (f.t < p.grasp || f.t > carry_end) continue;
        const int oi = static_cast<int>(std::find(e.objects.begin(), e.objects.end(), p.object) - e.objects.begin());
        if (oi < static_cast<int>(f.objects.size())) top = std::max(top, f.objects[oi][2]);
      }
      g.lift = std::clamp(top - X_WO.translation().z(), 0.05, 0.20);
      const record::Frame& fr = At(*frames, p.release);
      PlaceCandidate pc;
      pc.base = ToPlanar(EdgeFrame(options.task.to, X_WO_placed.translation()).inverse() * base_at(fr));
      pc.torso = kin.torso_dof >= 0 ? model_q(fr)[kin.torso_dof] : 0.0;
      pc.arm = p.gripper;
      pc.error = error;
      pc.episode = e.id;
      ObjectSkill* skill = nullptr;
      for (ObjectSkill& s : model.objects) {
        if (s.object == p.object) skill = &s;
      }
      if (!skill) {
        model.objects.push_back({});
        skill = &model.objects.back();
        skill->object = p.object;
        skill->lying = lying;
      }
      skill->grasps.push_back(g);
      skill->places.push_back(pc);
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
