// The travel posture, the torso's heights at the source and the target, and getting back to
// travel after a delivery or a failure.
#include <algorithm>
#include <cmath>

#include "deimos/act/executor_internal.h"
#include "deimos/learn/learner.h"

namespace deimos::act {

using namespace internal;

// While the robot with configuration `q` (null: the robot as it stands, its torso moving on)
// touches the furniture (within `margin`) where the base stands, the base backs straight out, 5 cm at a time, at most `max` m, the robot as it
// stands sliding out level. With `keep_clear`, a step that would put the robot as it stands
// into the furniture is not taken.
void Executor::Impl::BackOut(const std::vector<double>* q, double margin, std::span<const int> ignore, double max, bool keep_clear) {
  const double yaw = YawOf(cur.X_WB);
  for (double d = 0.05; d <= max && checker->Check(cur.X_WB, q ? *q : cur.q, {}, ignore, margin).colliding; d += 0.05) {
    Waypoint w = cur;
    w.X_WB.translation() -= 0.05 * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
    if (keep_clear && checker->Check(w.X_WB, cur.q, {}, ignore, 0.0).colliding) break;
    Move({w});
  }
}

void Executor::Impl::ToTravel() {
  checker->Update(state());
  std::vector<int> ignore;
  if (object >= 0) ignore.push_back(object);
  BackOut(nullptr, 0.005, ignore, 1.0, false);
  // Where the travel posture itself touches the furniture here (the arm that did nothing over
  // a higher surface), the base backs out, the arms as they are, until it does not.
  std::vector<double> arms_at_travel = cur.q;
  for (size_t a = 0; a < profile->arms.size(); ++a) {
    for (const kinematics::ChainDof& dof : chain(static_cast<int>(a)).dofs()) arms_at_travel[dof.model_dof] = travel_q[dof.model_dof];
  }
  BackOut(&arms_at_travel, 0.005, ignore, 0.6, true);
  for (size_t a = 0; a < profile->arms.size(); ++a) {
    std::vector<double> goal(chain(a).num_dofs()), now_q(chain(a).num_dofs());
    chain(a).FromModel(travel_q, goal);
    chain(a).FromModel(cur.q, now_q);
    bool same = true;
    for (size_t j = 0; j < goal.size(); ++j) same = same && std::abs(goal[j] - now_q[j]) < 1e-6;
    if (same) continue;
    Obstacles o;
    o.margin = 0.005;
    if (object >= 0) o.ignore = {object};
    std::string why;
    if (!PlanArmTo(static_cast<int>(a), goal, o, why)) {
      // Up a little first (out of whatever the arm is in), then again.
      std::vector<Waypoint> line;
      const RigidTransform X_WC = ToolNow(static_cast<int>(a));
      std::string why2;
      if (Line(static_cast<int>(a), cur.X_WB, cur.q, Lifted(X_WC, 0.08), o, line, why2)) Move(line);
      if (!PlanArmTo(static_cast<int>(a), goal, o, why)) {
        Emit({0, object >= 0 ? world->objects[object].name : "", "task", "planning_failed",
              "cannot bring the arms back to travel: " + why});
        stage = Stage::kDone;
        return;
      }
    }
  }
  // Gripper and torso as travel wants them.
  Waypoint w = cur;
  w.q = travel_q;
  Move({w});
  if (!self->runs_.empty()) {
    run().sim_end = now() + traj.size() / session->rate();
    run().wall_seconds = Since(object_t0);
  }
  ++k;
  stage = Stage::kStart;
}

void Executor::Impl::TravelPosture() {
  skill = nullptr;
  for (int o : order) {
    const learn::ObjectSkill* s = skills.Find(world->objects[o].name);
    if (s && !s->grasps.empty() && !skill) skill = s;
  }
  if (!skill) return;  // nothing learned: the rest posture
  const learn::GraspCandidate& g = *NthTypical(0);
  const Eigen::Matrix3d R_BC = Eigen::AngleAxisd(-g.base[2], Eigen::Vector3d::UnitZ()).toRotationMatrix() * g.X_OC.linear();
  const RigidTransform X_WB = RigidTransform::Identity();
  kinematics::ForwardKinematics(*robot, *fk, travel_q, X_WB);
  for (size_t a = 0; a < profile->arms.size(); ++a) {
    const kinematics::KinematicChain& c = chain(static_cast<int>(a));
    const int shoulder = robot->joint(c.model_joints().front()).child_link;
    const Eigen::Vector3d p_shoulder = fk->X_WL(shoulder).translation();
    RigidTransform X_WC = RigidTransform::Identity();
    X_WC.linear() = R_BC;
    // Above the higher of the two surfaces the robot works at, so that standing at either the
    // arm it does not use clears it (the source's height alone put the arms into a higher target).
    const double top = std::max(task->from.X_WF.translation().z(), task->to.X_WF.translation().z());
    bool found = false;
    for (double ahead : {0.30, 0.20, 0.40}) {
      for (double above : {0.22, 0.30, 0.15, 0.10}) {
        X_WC.translation() = Eigen::Vector3d(p_shoulder.x() + ahead, p_shoulder.y(), top + above);
        std::vector<double> q;
        if (!found && Ik(static_cast<int>(a), X_WB, travel_q, X_WC, q)) {
          travel_q = WithArm(travel_q, static_cast<int>(a), q);
          found = true;
        }
      }
    }
  }
  skill = nullptr;
}

// The torso at the source and at the target: what the demonstrations held there (the median
// of the grasps' and of the places'), raised or lowered by how much higher this trial's surface
// is than theirs, for a torso that slides along the vertical, within its limits. A skill file
// that does not say its surfaces' heights gives the grasps' median for both. False: no grasp
// to take it from.
bool Executor::Impl::StageTorsos() {
  std::vector<double> grasp_torso, place_torso, from, to;
  for (const learn::ObjectSkill& s : skills.objects) {
    for (const learn::GraspCandidate& g : s.grasps) {
      grasp_torso.push_back(g.torso);
      if (std::isfinite(g.surface)) from.push_back(g.surface);
    }
    for (const learn::PlaceCandidate& p : s.places) {
      place_torso.push_back(p.torso);
      if (std::isfinite(p.surface)) to.push_back(p.surface);
    }
  }
  if (grasp_torso.empty()) return false;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const model::Dof& d = robot->dofs()[torso_dof];
  const model::Joint& j = robot->joint(d.joint);
  double vertical = 0;  // how much of the torso's travel is up, in the base's frame
  if (j.type == model::JointType::kPrismatic) {
    kinematics::ForwardKinematics(*robot, *fk, travel_q, RigidTransform::Identity());
    vertical = ((fk->X_WL(j.parent_link) * j.X_PJ).linear() * j.axis).z();
  }
  auto follow = [&](double torso, double height_change) {
    return std::clamp(torso + (std::abs(vertical) > 0.5 ? height_change / vertical : 0.0), d.lower, d.upper);
  };
  fetch_torso = follow(median(grasp_torso), from.empty() ? 0.0 : task->from.X_WF.translation().z() - median(from));
  deliver_torso = to.empty() || place_torso.empty() ? fetch_torso
                                                    : follow(median(place_torso), task->to.X_WF.translation().z() - median(to));
  return true;
}

}  // namespace deimos::act
