#include "deimos/session/session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "deimos/model/urdf_loader.h"
#include "deimos/rig/collisions.h"
#include "deimos/rig/mesh_import.h"

namespace deimos::session {

Result<sim::WorldModel> LoadWorld(const std::filesystem::path& path, const std::vector<std::filesystem::path>& package_path,
                                  Diagnostics& diagnostics) {
  return sim::LoadWorld(path, package_path, diagnostics,
                        [](std::shared_ptr<const model::RobotModel> furniture, Diagnostics& d)
                            -> Result<std::shared_ptr<const model::RobotModel>> {
                          const bool needed = std::any_of(furniture->links().begin(), furniture->links().end(), [](const model::Link& l) {
                            return l.collisions.empty() && !l.visuals.empty();
                          });
                          if (!needed) return furniture;
                          return rig::DeriveCollisions(*furniture, {}, d);
                        });
}

std::vector<sim::GripperSpec> GrippersOf(const embody::RobotProfile& profile) {
  std::vector<sim::GripperSpec> grippers;
  for (const embody::ArmProfile& arm : profile.arms) {
    grippers.push_back({arm.name, arm.gripper.dofs, arm.gripper.open, arm.gripper.closed});
  }
  return grippers;
}

Result<std::unique_ptr<Session>> Session::Create(std::shared_ptr<const model::RobotModel> robot, embody::RobotProfile profile,
                                                 const sim::WorldModel& world, SessionOptions options) {
  if (!(options.rate > 0 && options.rate <= 1000)) return InvalidInput("session rate must be in (0, 1000] Hz");
  auto session = std::unique_ptr<Session>(new Session());
  options.mapping.X_WS = world.X_WB_start;
  if (profile.locomotion) options.mapping.base = embody::BaseMode::kLocomotion;  // the profile asks for it
  std::vector<sim::GripperSpec> grippers = GrippersOf(profile);
  // Collision meshes MuJoCo cannot read (Collada: TIAGo's) go in as their vertices.
  if (!options.sim.mjcf.read_mesh) options.sim.mjcf.read_mesh = rig::ImportMeshVertices;
  options.sim.mjcf.envelopes = profile.envelopes;
  auto mapping = embody::BodyMapping::Create(robot, std::move(profile), options.mapping);
  if (!mapping.ok()) return mapping.error();
  auto sim = sim::SimModel::Create(world, robot, std::move(grippers), options.sim);
  if (!sim.ok()) return sim.error();
  session->options_ = options;
  session->robot_ = robot;
  session->mapping_ = *mapping;
  session->sim_ = *sim;
  // The mapping's points of interest that do not change: the task's places; and which
  // furniture links move (their poses are gathered each tick).
  if (world.task) {
    for (const sim::Placement& place : world.task->places) {
      session->task_places_.push_back(world.task->X_WO(place).translation());
    }
  }
  const model::RobotModel& furniture = *world.furniture;
  std::vector<bool> moves(static_cast<size_t>(furniture.num_links()), false);
  for (int l = 1; l < furniture.num_links(); ++l) {  // parents first
    const model::Link& link = furniture.link(l);
    moves[l] = moves[link.parent_link] || furniture.joint(link.parent_joint).type != model::JointType::kFixed;
    if (moves[l] && !link.collisions.empty()) session->moving_parts_.push_back(l);
  }
  session->furniture_fk_ = std::make_unique<kinematics::KinematicsData>(furniture);
  session->interest_.reserve(world.objects.size() + session->moving_parts_.size() + session->task_places_.size());
  session->Reset();
  return session;
}

Result<std::unique_ptr<Session>> Session::Load(const std::filesystem::path& robot_urdf, const std::filesystem::path& profile,
                                               const std::filesystem::path& world,
                                               const std::vector<std::filesystem::path>& package_path,
                                               Diagnostics& diagnostics, SessionOptions options) {
  model::UrdfLoadOptions load;  // meshes resolved: the collision meshes are the simulation's
  load.package_path = package_path;
  auto r = model::LoadUrdfFile(robot_urdf, load, diagnostics);
  if (!r.ok()) return r.error();
  auto p = embody::LoadProfile(profile, **r);
  if (!p.ok()) return p.error();
  auto w = LoadWorld(world, package_path, diagnostics);
  if (!w.ok()) return w.error();
  return Create(*r, std::move(p).value(), *w, std::move(options));
}

void Session::Reset() {
  state_ = mapping_->MakeState();
  world_ = std::make_unique<sim::WorldState>(sim_);
  world_->PlaceRobot(world_->X_WB(), state_.last().q);  // standing at rest until someone drives
  ticks_ = 0;
  mapped_ = driven_ = false;
  if (!fk_) fk_ = std::make_unique<kinematics::KinematicsData>(*robot_);
  drive_q_.assign(static_cast<size_t>(robot_->num_dofs()), 0.0);
  driven_out_ = state_.last();
  driven_out_.events.clear();
  driven_out_.haptics.clear();
}

void Session::GatherInterest() {
  interest_.clear();
  for (int o = 0; o < sim_->num_objects(); ++o) {
    if (world_->holder(o) < 0) interest_.push_back(world_->ObjectPose(o).translation());
  }
  if (!moving_parts_.empty()) {
    const model::RobotModel& furniture = *sim_->world().furniture;
    world_->FurnitureConfiguration(furniture_q_);
    kinematics::ForwardKinematics(furniture, *furniture_fk_, furniture_q_, RigidTransform::Identity());
    for (int l : moving_parts_) interest_.push_back(furniture_fk_->X_WL(l).translation());
  }
  interest_.insert(interest_.end(), task_places_.begin(), task_places_.end());
}

void Session::Tick(const embody::OperatorInput& input) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  GatherInterest();
  mapping_->Step(state_, input, interest_);
  const embody::BodyOutput& out = state_.last();
  const auto t1 = Clock::now();
  world_->SetRobotTarget(out.X_WB, out.q);
  world_->Step(1.0 / options_.rate);
  const auto t2 = Clock::now();
  mapping_seconds_ = std::chrono::duration<double>(t1 - t0).count();
  world_seconds_ = std::chrono::duration<double>(t2 - t1).count();
  mapped_ = true;
  driven_ = false;
  ++ticks_;
}

void Session::Drive(const RigidTransform& X_WB, std::span<const double> q) {
  if (q.size() != static_cast<size_t>(robot_->num_dofs())) {
    throw std::invalid_argument("Session::Drive(): q has size " + std::to_string(q.size()) + ", expected " +
                                std::to_string(robot_->num_dofs()));
  }
  if (!X_WB.matrix().allFinite() || !std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); })) {
    throw std::invalid_argument("Session::Drive(): non-finite base pose or configuration");
  }
  const auto t0 = std::chrono::steady_clock::now();
  // Within the robot's limits, as the mapping keeps a person's commands: what the real robot can do.
  for (int i = 0; i < robot_->num_dofs(); ++i) {
    const model::Dof& d = robot_->dofs()[i];
    drive_q_[i] = d.bounded ? std::clamp(q[i], d.lower, d.upper) : q[i];
  }
  world_->SetRobotTarget(X_WB, drive_q_);
  world_->Step(1.0 / options_.rate);
  // What the robot did, in the mapping's terms: every arm on its tool centre.
  const auto q_done = world_->robot_q();
  kinematics::ForwardKinematics(*robot_, *fk_, q_done, world_->X_WB());
  driven_out_.time = world_->time();
  driven_out_.X_WB = world_->X_WB();
  std::copy(q_done.begin(), q_done.end(), driven_out_.q.begin());
  const embody::RobotProfile& profile = mapping_->profile();
  for (size_t a = 0; a < driven_out_.arms.size(); ++a) {
    embody::ArmOutput& arm = driven_out_.arms[a];
    arm.attached = true;
    arm.ik_status = kinematics::IkStatus::kConverged;
    arm.position_error = arm.orientation_error = 0;
    arm.X_WC_target = fk_->X_WL(mapping_->chain(static_cast<int>(a)).tip_link()) * profile.arms[a].X_TC;
    arm.reach_extension = 0;
    arm.gripper = world_->GripOf(static_cast<int>(a)).closure;
  }
  world_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  mapping_seconds_ = 0;
  mapped_ = false;
  driven_ = true;
  ++ticks_;
}

void Session::Hold() {
  const auto t0 = std::chrono::steady_clock::now();
  const auto q = world_->robot_q();
  hold_q_.assign(q.begin(), q.end());
  world_->SetRobotTarget(world_->X_WB(), hold_q_);
  world_->Step(1.0 / options_.rate);
  world_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  mapping_seconds_ = 0;
  mapped_ = driven_ = false;
  ++ticks_;
}

namespace {

// The calibration the mapping measured and the stage scale it set: a point p of the person's
// stage is the robot's at body_centre + body_scale * (p - body_centre).
nlohmann::json CalibrationOf(const embody::MappingState& m) {
  const embody::BodyOutput& out = m.last();
  return {{"eye_height", m.person_eye_height()},
          {"arm_length", m.person_arm_length()},
          {"body_scale", out.body_scale},
          {"body_centre", {out.body_centre.x(), out.body_centre.y()}}};
}

std::string Fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

std::string Session::Describe(const sim::Event& e) const {
  const model::RobotModel& furniture = *sim_->world().furniture;
  auto object = [&](int o) { return o >= 0 ? sim_->world().objects[o].name : std::string("-"); };
  auto surface = [&]() {  // the object or furniture link the event is about, besides its subject
    if ((e.type == sim::EventType::kGraspBegin || e.type == sim::EventType::kGraspEnd) && e.object >= 0) return object(e.object);
    return e.on_object >= 0 ? object(e.on_object) : e.furniture_link >= 0 ? furniture.link(e.furniture_link).name : std::string("-");
  };
  std::string line = std::string(sim::ToString(e.type));
  switch (e.type) {
    case sim::EventType::kCollisionBegin:
    case sim::EventType::kCollisionEnd:
      line += "  " + robot_->link(e.robot_link).name + " with " + furniture.link(e.furniture_link).name;
      if (e.type == sim::EventType::kCollisionBegin) line += ", depth " + Fixed(e.value * 1000, 1) + " mm";
      break;
    case sim::EventType::kSupportBegin:
    case sim::EventType::kSupportEnd: line += "  " + object(e.object) + " on " + surface(); break;
    case sim::EventType::kGraspBegin:
    case sim::EventType::kGraspEnd: line += "  " + sim_->gripper(e.gripper).name + " gripper, " + surface(); break;
    case sim::EventType::kDropped: line += "  " + object(e.object) + ", fell " + Fixed(e.value, 2) + " m"; break;
    case sim::EventType::kFellToFloor: line += "  " + object(e.object); break;
    case sim::EventType::kPhysicsRecovered:
      line += "  the step was undone and the objects stopped";
      if (e.object >= 0) line += " (" + object(e.object) + " at " + Fixed(e.value, 1) + " m/s before)";
      break;
  }
  return line;
}

std::string Session::Describe(const embody::Event& e) const {
  std::string line = std::string(embody::ToString(e.type));
  if (e.arm >= 0) line += "  " + mapping_->profile().arms[e.arm].name + " arm";
  if (e.type == embody::EventType::kJointAtLimit) line += "  " + robot_->dofs()[e.dof].name + " at " + Fixed(e.value, 3);
  if (e.type == embody::EventType::kCalibrationDone) {
    line += "  eye height " + Fixed(e.value, 3) + " m, arm length " + Fixed(e.value2, 3) + " m";
    const double k = state_.last().body_scale;  // set by the calibration this event reports
    if (k != 1) line += ", the robot " + Fixed(k, 2) + "x their size";
  }
  if (e.type == embody::EventType::kDetached) {
    line += ", " + std::string(embody::ToString(e.reason)) + " (" + Fixed(e.value * 100, 1) + " cm, " + Fixed(e.value2, 2) +
            " rad off the hand)";
  }
  return line;
}

std::string Session::ToJson(const sim::Event& e) const {
  nlohmann::json j;
  j["time"] = e.time;
  j["event"] = sim::ToString(e.type);
  if (e.robot_link >= 0) j["robot_link"] = robot_->link(e.robot_link).name;
  if (e.furniture_link >= 0) j["furniture_link"] = sim_->world().furniture->link(e.furniture_link).name;
  if (e.object >= 0) j["object"] = sim_->world().objects[e.object].name;
  if (e.on_object >= 0) j["on_object"] = sim_->world().objects[e.on_object].name;
  if (e.gripper >= 0) j["gripper"] = sim_->gripper(e.gripper).name;
  if (e.type == sim::EventType::kCollisionBegin || e.type == sim::EventType::kCollisionEnd) j["depth"] = e.value;
  if (e.type == sim::EventType::kDropped) j["fall"] = e.value;
  if (e.type == sim::EventType::kPhysicsRecovered) j["speed"] = e.value;
  if (e.type == sim::EventType::kGraspBegin && e.object >= 0 && world_->held_object(e.gripper) == e.object) {
    // How it is held: the object in the palm link's frame, and the palm link (for learning grasps).
    const RigidTransform X = world_->HeldPose(e.gripper);
    const Eigen::Quaterniond q(X.linear());
    j["palm_link"] = robot_->link(sim_->palm_link(e.gripper)).name;
    j["object_in_palm"] = {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()};
  }
  return j.dump();
}

std::string Session::CalibrationJson() const {
  return state_.person_eye_height() > 0 ? CalibrationOf(state_).dump() : std::string();
}

std::string Session::ToJson(const embody::Event& e) const {
  nlohmann::json j;
  j["time"] = e.time;
  j["event"] = embody::ToString(e.type);
  if (e.arm >= 0) j["arm"] = mapping_->profile().arms[e.arm].name;
  if (e.dof >= 0) {
    j["joint"] = robot_->dofs()[e.dof].name;
    j["limit"] = e.value;
  }
  if (e.type == embody::EventType::kCalibrationDone) j.update(CalibrationOf(state_));  // this tick's (body_events)
  if (e.type == embody::EventType::kDetached) {
    j["reason"] = embody::ToString(e.reason);
    j["position_error"] = e.value;
    j["orientation_error"] = e.value2;
  }
  return j.dump();
}

}  // namespace deimos::session
