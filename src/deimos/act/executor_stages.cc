// The stages of one object, from choosing it to letting it go: approach, close, lift, descend,
// open, retreat, and the plan that runs them in turn.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "deimos/act/executor_internal.h"
#include "deimos/learn/learner.h"

namespace deimos::act {

using namespace internal;

RigidTransform Executor::Impl::GraspFrame() const {
  const RigidTransform X_WO = state().ObjectPose(object);
  const double yaw = skill->lying ? YawOf(X_WO) : YawOf(task->from.X_WF);
  return YawFrame(X_WO.translation(), yaw);
}

void Executor::Impl::StartObject() {
  if (k >= order.size()) {
    Emit({0, "", "task", "done", ""});
    stage = Stage::kDone;
    return;
  }
  object = order[k];
  if (torso_dof >= 0) travel_q[torso_dof] = fetch_torso;  // reached during the drive, awaited before the approach
  lifted_for_torso = false;
  raised_carried = false;
  const std::string& name = world->objects[object].name;
  skill = skills.Find(name);
  place = task->PlaceOf(name);
  self->runs_.push_back({});
  run().object = name;
  run().sim_start = now();
  object_t0 = Clock::now();
  stage = Stage::kFetchBase;
  if (!skill || skill->grasps.empty() || skill->places.empty()) {
    arm = -1;
    Fail("fetch", "no_skill", "the skill model has nothing for the " + name + " (no episode that moved it was kept)");
  }
}

RigidTransform Executor::Impl::Pregrasp(const RigidTransform& X_WC, const RigidTransform& X_WO, const learn::GraspCandidate& g) const {
  RigidTransform X = X_WC;
  X.translation() -= opt.pregrasp * (X_WO.linear() * g.approach);
  return X;
}

void Executor::Impl::Approach() {
  if (torso_dof >= 0 && std::abs(torso_now - travel_q[torso_dof]) > 1e-9) {
    AwaitTorso();  // the grasp was checked at the travel height
    return;
  }
  checker->Update(state());
  const RigidTransform X_WO_ = GraspFrame();  // where the object really is now
  const RigidTransform X_WC = X_WO_ * grasp->X_OC;
  std::vector<double> cp;
  std::string why;
  if (!Ik(arm, cur.X_WB, cur.q, Pregrasp(X_WC, X_WO_, *grasp), cp)) {
    Fail("fetch", "arm_unreachable", "the pre-grasp is out of reach");
    return;
  }
  Obstacles free;
  free.margin = 0.01;
  if (!PlanArmTo(arm, cp, free, why)) {
    Fail("fetch", "planning_failed", why);
    return;
  }
  Obstacles touch;
  touch.margin = 0.0;
  touch.ignore = {object};
  std::vector<Waypoint> line;
  if (!Line(arm, cur.X_WB, cur.q, X_WC, touch, line, why)) {
    Fail("fetch", "arm_unreachable", "approach: " + why);
    return;
  }
  Move(line);
  SetGripper(1.0);
  stage = Stage::kClose;
}

bool Executor::Impl::LiftLine(int a, const RigidTransform& X_WB, const std::vector<double>& q, const learn::GraspCandidate& g,
                              std::vector<Waypoint>& line, std::string& why) {
  Obstacles o;
  o.margin = 0.0;
  o.ignore = {object};
  kinematics::ForwardKinematics(*robot, *fk, q, X_WB);
  const RigidTransform X_WC = fk->X_WL(chain(a).tip_link()) * profile->arms[a].X_TC;
  // As high as the demonstrations lifted it, and higher where the target surface is: carried
  // at the source's height, the object (and the hand) would drive into a higher target's edge.
  const double rise = task->to.X_WF.translation().z() - task->from.X_WF.translation().z() + opt.carry_clearance;
  for (double lift : {std::max(g.lift, rise), g.lift}) {
    line.clear();
    if (Line(a, X_WB, q, Lifted(X_WC, lift), o, line, why, 0.03)) return true;
    if (lift == g.lift) break;
  }
  return false;
}

// Before the drive to a target higher than the object was lifted (LiftLine's higher lift blocked
// under a shelf's board above the source), the object raised to `carry_clearance` over the
// target's height: carried lower, it would be in the target's edge at every base pose there
// (kitchen_15003: a cup from a 0.75 m shelf to a 0.97 m counter). Drawn towards the base first,
// as far as it takes to come out from under what is above it. True when the arm moves.
bool Executor::Impl::RaiseCarried() {
  const double foot = state().ObjectPose(object).translation().z() - rest_height;
  const double need = task->to.X_WF.translation().z() + opt.carry_clearance - foot;
  if (need < 0.005) return false;
  Obstacles o;
  o.held = Held();
  o.margin = 0.0;
  const RigidTransform X_WC = ToolNow(arm);
  Eigen::Vector3d in = cur.X_WB.translation() - X_WC.translation();
  in.z() = 0;
  if (in.norm() < 1e-6) return false;
  in.normalize();
  for (const double back : {0.0, 0.1, 0.2, 0.3}) {
    std::vector<Waypoint> line, up;
    std::string why;
    RigidTransform X_in = X_WC;
    X_in.translation() += back * in;
    if (back > 0 && !Line(arm, cur.X_WB, cur.q, X_in, o, line, why)) continue;
    const std::vector<double>& q_in = line.empty() ? cur.q : line.back().q;
    if (!Line(arm, cur.X_WB, q_in, Lifted(X_in, need), o, up, why)) continue;
    line.insert(line.end(), up.begin(), up.end());
    char buf[48];
    std::snprintf(buf, sizeof buf, " raised %.2f m over the target's height", need);
    Emit({0, run().object, "deliver", "raised", "the " + run().object + buf});
    Move(line);
    return true;
  }
  return false;
}

void Executor::Impl::Close() {
  if (state().held_object(gripper()) != object) {
    Fail("fetch", "grasp_missed", "the gripper closed without holding the " + run().object);
    return;
  }
  Emit({0, run().object, "fetch", "grasped", ""});
  std::vector<Waypoint> line;
  std::string why;
  if (!LiftLine(arm, cur.X_WB, cur.q, *grasp, line, why)) {
    Fail("fetch", "arm_unreachable", "lift: " + why);
    return;
  }
  Move(line);
  Wait(0.2);
  stage = Stage::kLift;
}

sim::HeldObject Executor::Impl::Held() const {
  return {gripper(), object, state().HeldPose(gripper())};
}

void Executor::Impl::Lift() {
  if (state().held_object(gripper()) != object) {
    Fail("fetch", "dropped", "the " + run().object + " slipped out while lifting");
    return;
  }
  run().fetched = true;
  stage = Stage::kDeliverBase;
}

// Where the tool must be for the held object to stand at X_WO_goal's position, the arm turned
// with the base by `turn` from how it held the object at the grasp.
RigidTransform Executor::Impl::PlaceTool(const Eigen::Vector3d& p_WO, double turn) {
  const RigidTransform X_WC = ToolNow(arm);
  const RigidTransform X_WP = fk->X_WL(session->sim_model().palm_link(gripper()));
  const RigidTransform X_CO = X_WC.inverse() * X_WP * state().HeldPose(gripper());
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix() * X_WC.linear();
  X.translation() = p_WO - X.linear() * X_CO.translation();
  return X;
}

Eigen::Vector3d Executor::Impl::PlaceTarget() const {
  Eigen::Vector3d p = task->X_WO(*place).translation();
  p.z() = task->to.X_WF.translation().z() + rest_height + opt.place_clearance;
  return p;
}

void Executor::Impl::Descend() {
  if (state().held_object(gripper()) != object) {
    Fail("deliver", "dropped", "the " + run().object + " fell while carrying");
    return;
  }
  checker->Update(state());
  // The tool now turns with the base: recompute from the new base (no further turn).
  const Eigen::Vector3d p = PlaceTarget();
  const RigidTransform X_WC = PlaceTool(p, 0.0);
  std::vector<double> cp;
  std::string why;
  if (torso_dof >= 0 && std::abs(torso_now - deliver_torso) > 1e-9) {
    if (deliver_torso < torso_now && !lifted_for_torso) {
      // Coming down (from a torso raised at the source, or a source higher than the target):
      // the tool first over the pre-place by as much as the torso lowers it, so that the held
      // object comes down onto the pre-place, not into the target's edge. Where that is out of
      // reach, the torso comes down as the arm is.
      lifted_for_torso = true;
      std::vector<double> low = cur.q;
      low[torso_dof] = deliver_torso;
      kinematics::ForwardKinematics(*robot, *fk, low, cur.X_WB);
      const double z_low = (fk->X_WL(chain(arm).tip_link()) * profile->arms[arm].X_TC).translation().z();
      const double drop = ToolNow(arm).translation().z() - z_low;
      Obstacles o;
      o.held = Held();
      o.margin = 0.01;
      std::vector<double> cu;
      if (drop > 0 && Ik(arm, cur.X_WB, cur.q, Lifted(X_WC, opt.place_above + drop), cu) && PlanArmTo(arm, cu, o, why)) return;
      why.clear();
    }
    travel_q[torso_dof] = deliver_torso;
    AwaitTorso();  // the place was checked at the target's torso height
    return;
  }
  if (!Ik(arm, cur.X_WB, cur.q, Lifted(X_WC, opt.place_above), cp)) {
    Fail("deliver", "arm_unreachable", "the pre-place is out of reach");
    return;
  }
  Obstacles o;
  o.held = Held();
  o.margin = 0.01;
  if (!PlanArmTo(arm, cp, o, why)) {
    Fail("deliver", "planning_failed", why);
    return;
  }
  o.margin = 0.0;
  std::vector<Waypoint> line;
  // The last 2 cm may touch the target surface (the fingers of a gripper holding a flat
  // object reach below it).
  if (!Line(arm, cur.X_WB, cur.q, X_WC, o, line, why, 0.0, 0.02)) {
    Fail("deliver", "arm_unreachable", "placing: " + why);
    return;
  }
  Move(line);
  SetGripper(0.0);
  stage = Stage::kOpen;
}

void Executor::Impl::Open() {
  if (state().held_object(gripper()) == object) {
    Fail("deliver", "planning_failed", "the gripper opened but still holds the " + run().object);
    return;
  }
  Emit({0, run().object, "deliver", "released", ""});
  run().released = true;
  std::vector<Waypoint> line;
  std::string why;
  Obstacles o;
  o.margin = 0.0;
  o.ignore = {object};
  const RigidTransform X_WC = ToolNow(arm);
  if (Line(arm, cur.X_WB, cur.q, Lifted(X_WC, opt.retreat), o, line, why, 0.03)) Move(line);
  stage = Stage::kRetreat;
}

// Back to the travel posture (after a delivery or a failure), then the next object.
void Executor::Impl::Retreat() {
  checker->Update(state());
  if (run().released) {
    const auto [link, on_object] = state().support(object);
    const int target = world->furniture->FindLink(task->to.link).value_or(-1);
    const Eigen::Vector3d p = state().ObjectPose(object).translation(), goal = PlaceTarget();
    const double off = (p.head<2>() - goal.head<2>()).norm();
    if (link == target && off < 0.05) {
      Emit({0, run().object, "deliver", "placed", ""});
    } else {
      Fail("deliver", "placed_out_of_place",
           "the " + run().object + " came to rest " + std::to_string(off) + " m from its place" +
               (link == target ? "" : ", not on the target surface"));
    }
  }
  ToTravel();
}

void Executor::Impl::Recover() {
  if (arm >= 0 && state().held_object(gripper()) >= 0) {
    SetGripper(0.0);
    return;  // opened; then back to travel
  }
  ToTravel();
}

// Plans the next stage; returns when there is something to play or the task is done.
void Executor::Impl::Plan() {
  for (int guard = 0; guard < 64 && next >= traj.size() && stage != Stage::kDone; ++guard) {
    traj.clear();
    next = 0;
    switch (stage) {
      case Stage::kStart: StartObject(); break;
      case Stage::kFetchBase: FetchBase(); break;
      case Stage::kApproach: Approach(); break;
      case Stage::kClose: Close(); break;
      case Stage::kLift: Lift(); break;
      case Stage::kDeliverBase: DeliverBase(); break;
      case Stage::kDescend: Descend(); break;
      case Stage::kOpen: Open(); break;
      case Stage::kRetreat: Retreat(); break;
      case Stage::kRecover: {
        const bool holding = arm >= 0 && state().held_object(gripper()) >= 0;
        Recover();
        if (holding) stage = Stage::kRecover;  // after opening, the travel posture
        break;
      }
      case Stage::kDone: break;
    }
  }
}

}  // namespace deimos::act
