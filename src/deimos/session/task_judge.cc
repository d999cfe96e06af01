#include "deimos/session/task_judge.h"

#include <algorithm>
#include <cmath>

#include "deimos/kinematics/forward_kinematics.h"

namespace deimos::session {

PlacementVerdict JudgePlacement(const Session& s, const sim::Placement& place) {
  const sim::WorldModel& w = s.sim_model().world();
  const sim::WorldState& ws = s.world();
  PlacementVerdict v;
  v.object = place.object;
  const int i = w.FindObject(place.object);
  if (i < 0 || !w.task) {
    v.reason = "placed_out_of_place";
    return v;
  }
  const sim::Task& task = *w.task;
  const int target_link = w.furniture->FindLink(task.to.link).value_or(-1);
  const RigidTransform X_WO = ws.ObjectPose(i);
  v.end = X_WO.translation();
  const Eigen::Vector3d goal = (task.to.X_WF * place.X_FO).translation();
  v.distance = (X_WO.translation().head<2>() - goal.head<2>()).norm();
  const Eigen::Vector3d up = X_WO.linear() * (w.objects[i].X_WO_spawn.linear().transpose() * Eigen::Vector3d::UnitZ());
  v.tilt = std::acos(std::clamp(up.z(), -1.0, 1.0));
  const model::RobotModel& robot = s.mapping().robot();
  kinematics::KinematicsData fk(robot);
  kinematics::ForwardKinematics(robot, fk, ws.robot_q(), ws.X_WB());
  double gripper_gap = INFINITY;
  bool held = false;
  for (int g = 0; g < s.sim_model().num_grippers(); ++g) {
    held = held || ws.held_object(g) == i;
    gripper_gap = std::min(gripper_gap, (fk.X_WL(s.sim_model().palm_link(g)).translation() - X_WO.translation()).norm());
  }
  const int link = ws.support(i).first;
  if (held) {
    v.reason = "not released";
  } else if (link != target_link || v.distance > 0.05) {
    v.reason = "placed_out_of_place";
  } else if (place.upright && v.tilt > 20 * M_PI / 180) {
    v.reason = "tipped_over";
  } else if (gripper_gap < 0.1) {
    v.reason = "gripper_too_close";
  } else if (ws.ObjectSpeed(i) > 0.01) {
    v.reason = "still_moving";
  }
  v.placed = v.reason.empty();
  return v;
}

std::vector<PlacementVerdict> JudgeTask(const Session& s) {
  std::vector<PlacementVerdict> out;
  const sim::WorldModel& w = s.sim_model().world();
  if (!w.task) return out;
  for (const sim::Placement& place : w.task->places) out.push_back(JudgePlacement(s, place));
  return out;
}

}  // namespace deimos::session
