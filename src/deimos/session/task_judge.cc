#include "deimos/session/task_judge.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "deimos/kinematics/forward_kinematics.h"

namespace deimos::session {

namespace {

// Where each gripper's palm is now (world), by one forward kinematics of the simulated robot.
std::vector<Eigen::Vector3d> Palms(const Session& s) {
  const model::RobotModel& robot = s.mapping().robot();
  kinematics::KinematicsData fk(robot);
  kinematics::ForwardKinematics(robot, fk, s.world().robot_q(), s.world().X_WB());
  std::vector<Eigen::Vector3d> palms;
  for (int g = 0; g < s.sim_model().num_grippers(); ++g) palms.push_back(fk.X_WL(s.sim_model().palm_link(g)).translation());
  return palms;
}

// An object's verdict against a goal: resting on `target_link` within `within` of `goal`
// (horizontally), upright if it should be, let go of, no gripper near, still.
PlacementVerdict VerdictAt(const Session& s, const std::string& object, int target_link, const Eigen::Vector3d& goal, bool upright,
                           double within, const std::vector<Eigen::Vector3d>& palms) {
  const sim::WorldModel& w = s.sim_model().world();
  const sim::WorldState& ws = s.world();
  PlacementVerdict v;
  v.object = object;
  const int i = w.FindObject(object);
  if (i < 0) {
    v.reason = "placed_out_of_place";
    return v;
  }
  const RigidTransform X_WO = ws.ObjectPose(i);
  v.end = X_WO.translation();
  v.distance = (X_WO.translation().head<2>() - goal.head<2>()).norm();
  const Eigen::Vector3d up = X_WO.linear() * (w.objects[i].X_WO_spawn.linear().transpose() * Eigen::Vector3d::UnitZ());
  v.tilt = std::acos(std::clamp(up.z(), -1.0, 1.0));
  double gripper_gap = INFINITY;
  bool held = false;
  for (int g = 0; g < static_cast<int>(palms.size()); ++g) {
    held = held || ws.held_object(g) == i;
    gripper_gap = std::min(gripper_gap, (palms[g] - X_WO.translation()).norm());
  }
  const int link = ws.support(i).first;
  if (held) {
    v.reason = "not released";
  } else if (link < 0 || link != target_link || v.distance > within) {
    v.reason = "placed_out_of_place";
  } else if (upright && v.tilt > 20 * M_PI / 180) {
    v.reason = "tipped_over";
  } else if (gripper_gap < 0.1) {
    v.reason = "gripper_too_close";
  } else if (ws.ObjectSpeed(i) > 0.01) {
    v.reason = "still_moving";
  }
  v.placed = v.reason.empty();
  return v;
}

PlacementVerdict VerdictOf(const Session& s, const sim::Placement& place, const std::vector<Eigen::Vector3d>& palms) {
  const sim::WorldModel& w = s.sim_model().world();
  if (!w.task) {
    PlacementVerdict v;
    v.object = place.object;
    v.reason = "placed_out_of_place";
    return v;
  }
  const int target_link = w.furniture->FindLink(w.task->to.link).value_or(-1);
  return VerdictAt(s, place.object, target_link, w.task->X_WO(place).translation(), place.upright, 0.05, palms);
}

// The furniture's links where the simulation has them now (the furniture stands at the origin).
class FurnitureNow {
 public:
  explicit FurnitureNow(const Session& s) : furniture_(*s.sim_model().world().furniture), fk_(furniture_) {
    s.world().FurnitureConfiguration(q_);
    kinematics::ForwardKinematics(furniture_, fk_, q_, RigidTransform::Identity());
  }
  RigidTransform X_WL(int link) const { return fk_.X_WL(link); }

 private:
  const model::RobotModel& furniture_;
  kinematics::KinematicsData fk_;
  std::vector<double> q_;
};

PlacementVerdict VerdictOf(const Session& s, const LinkPlace& place, const FurnitureNow& furniture, const std::vector<Eigen::Vector3d>& palms) {
  const Eigen::Vector3d goal = (furniture.X_WL(place.link_index) * place.X_LO).translation();
  return VerdictAt(s, place.object, place.link_index, goal, place.upright, place.within, palms);
}

}  // namespace

PlacementVerdict JudgePlacement(const Session& s, const sim::Placement& place) { return VerdictOf(s, place, Palms(s)); }

PlacementVerdict JudgePlacement(const Session& s, const LinkPlace& place) { return VerdictOf(s, place, FurnitureNow(s), Palms(s)); }

RigidTransform PlaceInWorld(const Session& s, const LinkPlace& place) { return FurnitureNow(s).X_WL(place.link_index) * place.X_LO; }

std::vector<PlacementVerdict> JudgeTask(const Session& s) {
  std::vector<PlacementVerdict> out;
  const sim::WorldModel& w = s.sim_model().world();
  if (!w.task) return out;
  const std::vector<Eigen::Vector3d> palms = Palms(s);
  for (const sim::Placement& place : w.task->places) out.push_back(VerdictOf(s, place, palms));
  return out;
}

void TaskProgress::Start(const Session& s) {
  started_ = true;
  started_at_ = s.world().time();
  done_at_ = -1;
  already_done_ = false;
  ticks_ = detaches_ = collisions_ = drops_ = 0;
  judged_objects_.clear();
  placed_.clear();
  joint_dofs_.clear();
  last_q_.clear();
  const sim::WorldModel& w = s.sim_model().world();
  if (w.task) {
    for (const sim::Placement& p : w.task->places) {
      const bool whole = objects_.empty() && joints_.empty() && link_places_.empty();
      if (whole || std::find(objects_.begin(), objects_.end(), p.object) != objects_.end()) {
        judged_objects_.push_back(p.object);
      }
    }
  }
  places_ = judged_objects_.size();
  // (a card checked against another world: its places on links this furniture lacks do not count)
  std::erase_if(link_places_, [&](const LinkPlace& p) {
    return p.link_index < 0 || p.link_index >= w.furniture->num_links() || w.furniture->link(p.link_index).name != p.link ||
           w.FindObject(p.object) < 0;
  });
  for (const LinkPlace& p : link_places_) judged_objects_.push_back(p.object);
  const auto& dofs = w.furniture->dofs();
  for (const JointGoal& g : joints_) {
    const auto it = std::find_if(dofs.begin(), dofs.end(), [&](const model::Dof& d) { return d.name == g.joint; });
    if (it == dofs.end()) continue;  // the card was checked against another world
    joint_dofs_.push_back(static_cast<int>(it - dofs.begin()));
    judged_objects_.push_back(g.joint);
  }
  placed_.assign(judged_objects_.size(), false);
  // A world where the task is done already (someone did it, and the world was not reset): the
  // attempt cannot be judged; it never becomes done.
  if (!judged_objects_.empty()) {
    Judge(s);
    already_done_ = std::find(placed_.begin(), placed_.end(), false) == placed_.end();
  }
}

bool TaskProgress::Update(const Session& s) {
  if (!started_) return false;
  for (const embody::Event& e : s.body_events()) detaches_ += e.type == embody::EventType::kDetached;
  for (const sim::Event& e : s.world().events()) {
    collisions_ += e.type == sim::EventType::kCollisionBegin;
    drops_ += e.type == sim::EventType::kDropped || e.type == sim::EventType::kFellToFloor;
  }
  if (done() || already_done_ || judged_objects_.empty() || ++ticks_ % judge_every_ != 0) return false;
  Judge(s);
  if (std::find(placed_.begin(), placed_.end(), false) != placed_.end()) return false;
  done_at_ = s.world().time();
  return true;
}

void TaskProgress::Judge(const Session& s) {
  const sim::WorldModel& w = s.sim_model().world();
  if (places_ > 0 || !link_places_.empty()) {
    const std::vector<Eigen::Vector3d> palms = Palms(s);  // once for every place
    for (size_t i = 0; i < places_; ++i) {
      if (const sim::Placement* p = w.task->PlaceOf(judged_objects_[i])) placed_[i] = VerdictOf(s, *p, palms).placed;
    }
    if (!link_places_.empty()) {
      const FurnitureNow furniture(s);
      for (size_t k = 0; k < link_places_.size(); ++k) placed_[places_ + k] = VerdictOf(s, link_places_[k], furniture, palms).placed;
    }
  }
  if (joint_dofs_.empty()) return;
  // A joint goal: within its bounds, still since the last judgement (1 mm or 0.01 rad), and no
  // gripper holding the furniture (the person let go of the handle).
  s.world().FurnitureConfiguration(furniture_q_);
  bool held = false;
  for (int g = 0; g < static_cast<int>(s.mapping().profile().arms.size()); ++g) held |= s.world().held_furniture(g) >= 0;
  for (size_t k = 0; k < joint_dofs_.size(); ++k) {
    const double q = furniture_q_[static_cast<size_t>(joint_dofs_[k])];
    const bool still = !last_q_.empty() && std::abs(q - last_q_[static_cast<size_t>(joint_dofs_[k])]) < 1e-3;
    placed_[places_ + link_places_.size() + k] = !held && still && q >= joints_[k].at_least && q <= joints_[k].at_most;
  }
  last_q_ = furniture_q_;
}

double TaskProgress::elapsed(const Session& s) const {
  if (!started_) return 0;
  return (done() ? done_at_ : s.world().time()) - started_at_;
}

std::string TaskProgress::ScoreJson(const Session& s) const {
  const sim::WorldModel& w = s.sim_model().world();
  return nlohmann::json{{"task", w.task ? w.task->name : ""},
                        {"done", done()},
                        {"seconds", elapsed(s)},
                        {"placed", std::count(placed_.begin(), placed_.end(), true)},
                        {"of", placed_.size()},
                        {"detaches", detaches_},
                        {"collisions", collisions_},
                        {"drops", drops_}}
      .dump();
}

}  // namespace deimos::session
