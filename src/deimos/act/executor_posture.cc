// The travel posture, the torso's heights at the source and the target, and getting back to
// travel after a delivery or a failure.
#include <algorithm>
#include <cmath>

#include "deimos/act/executor_internal.h"
#include "deimos/learn/learner.h"

namespace deimos::act {

using namespace internal;

// While the robot with configuration `q` (null: the robot as it stands, its torso moving on)
// touches the furniture (within `margin`) where the base stands, the base backs straight out,
// 5 cm at a time, at most `max` m, the robot as it stands sliding out level. With `keep_clear`,
// a step that would put the robot as it stands into the furniture is not taken.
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
  // And where an arm folded (TuckIdle: what the next fetch may need of the arm it does not use)
  // would touch it: the fold is planned where the base stands, before the drive (the IAI
  // kitchen's island, where the delivery stood close to its front).
  if (opt.back_out_folded) {
    std::vector<double> folded = arms_at_travel;
    bool any = false;
    for (size_t a = 0; a < tuck_q.size(); ++a) {
      if (tuck_q[a].empty()) continue;
      folded = WithArm(folded, static_cast<int>(a), tuck_q[a]);
      any = true;
    }
    if (any) BackOut(&folded, 0.005, ignore, 0.6, true);
  }
  for (size_t a = 0; a < profile->arms.size(); ++a) {
    std::vector<double> goal;
    if (ArmThere(static_cast<int>(a), travel_q, goal)) continue;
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
  TuckPostures(R_BC);
  skill = nullptr;
}

// Folded: the tool below the shoulder and in front of it, over the base (short of its
// footprint's front), held as in travel or pointing down.
void Executor::Impl::TuckPostures(const Eigen::Matrix3d& R_BC) {
  const double front = profile->BaseFront();
  tuck_q.assign(profile->arms.size(), {});
  kinematics::ForwardKinematics(*robot, *fk, travel_q, RigidTransform::Identity());
  const Eigen::Matrix3d R_down = RotationFromRpy(M_PI / 2, M_PI / 2, 0);
  for (size_t a = 0; a < profile->arms.size(); ++a) {
    const kinematics::KinematicChain& c = chain(static_cast<int>(a));
    const Eigen::Vector3d p_shoulder = fk->X_WL(robot->joint(c.model_joints().front()).child_link).translation();
    for (const Eigen::Matrix3d& R : {R_BC, R_down}) {
      for (double ahead : opt.tuck_ahead) {
        for (double below : opt.tuck_below) {
          if (!tuck_q[a].empty() || p_shoulder.x() + ahead > front - 0.02) continue;
          RigidTransform X_BC = RigidTransform::Identity();
          X_BC.linear() = R;
          X_BC.translation() = p_shoulder + Eigen::Vector3d(ahead, 0, -below);
          std::vector<double> q;
          if (Ik(static_cast<int>(a), RigidTransform::Identity(), travel_q, X_BC, q)) tuck_q[a] = q;
        }
      }
    }
  }
}

bool Executor::Impl::ArmThere(int a, std::span<const double> q, std::vector<double>& goal) const {
  std::vector<double> now(chain(a).num_dofs());
  goal.resize(chain(a).num_dofs());
  chain(a).FromModel(q, goal);
  chain(a).FromModel(cur.q, now);
  for (size_t j = 0; j < goal.size(); ++j) {
    if (std::abs(goal[j] - now[j]) >= 1e-6) return false;
  }
  return true;
}

int Executor::Impl::ArmOfLink(int link) const {
  for (int l = link; l > 0; l = robot->link(l).parent_link) {
    const int j = robot->link(l).parent_joint;
    for (size_t a = 0; a < profile->arms.size(); ++a) {
      const std::span<const int> joints = chain(static_cast<int>(a)).model_joints();
      if (std::find(joints.begin(), joints.end(), j) != joints.end()) return static_cast<int>(a);
    }
  }
  return -1;
}

bool Executor::Impl::TuckIdle(int a, const RigidTransform& X_WB, std::vector<double>& q, sim::Collision& col,
                              const sim::HeldObject& held) {
  if (!col.colliding || col.robot_link < 0) return false;
  const int idle = ArmOfLink(col.robot_link);
  if (idle < 0 || idle == a || static_cast<size_t>(idle) >= tuck_q.size() || tuck_q[idle].empty()) return false;
  for (size_t b = 0; b < tuck_q.size(); ++b) {
    if (static_cast<int>(b) != a && !tuck_q[b].empty()) q = WithArm(q, static_cast<int>(b), tuck_q[b]);
  }
  col = checker->Check(X_WB, q, held, {}, opt.base_margin);
  return true;
}

bool Executor::Impl::BackIdle(int a, const RigidTransform& X_WF, RigidTransform& X_WB, std::span<const double> q,
                              sim::Collision& col, const sim::HeldObject& held, std::string& moved) {
  if (!col.colliding || col.robot_link < 0 || !(opt.clear_step > 0)) return false;
  const int idle = ArmOfLink(col.robot_link);
  if (idle < 0 || idle == a) return false;
  const Eigen::Vector3d back = -X_WF.linear().col(0);
  for (double d = opt.clear_step; d <= opt.clear_max + 1e-9; d += opt.clear_step) {
    RigidTransform X = X_WB;
    X.translation() += d * back;
    const sim::Collision c = checker->Check(X, q, held, {}, opt.base_margin);
    if (c.colliding) continue;
    char buf[96];
    std::snprintf(buf, sizeof buf, "moved %.2f m back, clear of ", d);
    moved += (moved.empty() ? "" : "; then ") + std::string(buf) + Describe(session->sim_model(), col);
    X_WB = X;
    col = c;
    return true;
  }
  return false;
}

bool Executor::Impl::IdleArmsTo(int a, const std::vector<double>& q, const sim::HeldObject& held, std::string& why) {
  for (size_t b = 0; b < profile->arms.size(); ++b) {
    std::vector<double> goal;
    if (static_cast<int>(b) == a || ArmThere(static_cast<int>(b), q, goal)) continue;
    Obstacles o;
    o.held = held;
    o.margin = 0.005;
    if (!PlanArmTo(static_cast<int>(b), goal, o, why)) {
      why = "cannot fold the " + profile->arms[b].name + " arm: " + why;
      return false;
    }
  }
  return true;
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
