#pragma once
/// @file
/// A session: one robot in one world, commanded each tick by a person (a headset, a desktop or
/// a scripted operator, through the body mapping of embody) or by the robot itself (a target
/// pose and configuration), and stepped through the physics world (sim). `deimos serve`, `deimos
/// sim`, the benches and the tests all drive it through the one tick of session/tick.h.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/embody/mapping.h"
#include "deimos/sim/simulation.h"

namespace deimos::session {


struct SessionOptions {
  embody::MappingOptions mapping;  ///< X_WS is replaced by the world's robot start
  sim::SimOptions sim;
  double rate = 90;  ///< ticks per second
};

/// Loads a world for simulation: sim::LoadWorld, with collision geometry derived from the
/// visuals of furniture links that have none (rig::DeriveCollisions; the IAI kitchen).
Result<sim::WorldModel> LoadWorld(const std::filesystem::path& path, const std::vector<std::filesystem::path>& package_path,
                                  Diagnostics& diagnostics);

/// The grippers of a profile's arms, as the simulation needs them (same order as the arms).
std::vector<sim::GripperSpec> GrippersOf(const embody::RobotProfile& profile);

class Session {
 public:
  /// Loads a robot URDF (meshes not resolved: the simulation uses collision primitives and
  /// STL/OBJ files only), its profile and a world (LoadWorld above), then Create()s. Errors name
  /// the file that failed; warnings go to `diagnostics`.
  static Result<std::unique_ptr<Session>> Load(const std::filesystem::path& robot_urdf, const std::filesystem::path& profile,
                                               const std::filesystem::path& world,
                                               const std::vector<std::filesystem::path>& package_path,
                                               Diagnostics& diagnostics, SessionOptions options = {});

  /// Builds the mapping and the physics world. Errors: a profile that does not fit the robot,
  /// a world MuJoCo rejects, a gripper with fewer than two fingers.
  static Result<std::unique_ptr<Session>> Create(std::shared_ptr<const model::RobotModel> robot, embody::RobotProfile profile,
                                                 const sim::WorldModel& world, SessionOptions options = {});

  /// One tick: maps `input`, moves the robot there and steps the world by 1/rate s.
  /// @throws std::invalid_argument for non-finite input (validate network input first).
  void Tick(const embody::OperatorInput& input);
  /// One tick commanded by the robot itself (an autonomous executor): the base goes to `X_WB`,
  /// the joints to `q` (model order, size robot.num_dofs(), clamped to the joint limits: what the
  /// real robot can do), the world steps. body() then says every arm is attached with its tool centre where `q` puts it
  /// (what the robot really did). Never allocates.
  /// @throws std::invalid_argument for a `q` of the wrong size or non-finite numbers.
  void Drive(const RigidTransform& X_WB, std::span<const double> q);
  /// One tick without an operator: the robot holds its pose, the world steps on (objects fall
  /// and settle). The mapping is not run.
  void Hold();
  /// Back to the start: the world at its spawn state, a fresh mapping state.
  void Reset();
  /// The mapping's events of the last tick (none after Hold()).
  const std::vector<embody::Event>& body_events() const { return mapped_ ? state_.last().events : no_events_; }
  /// True when the last tick was commanded (Tick() or Drive()), false after Hold() and Reset().
  bool commanded() const { return mapped_ || driven_; }

  const embody::BodyMapping& mapping() const { return *mapping_; }
  const embody::MappingState& mapping_state() const { return state_; }
  /// The command of the last tick: the mapping's output, or after Drive() the robot's own
  /// (world().robot_q() is what was simulated).
  const embody::BodyOutput& body() const { return driven_ ? driven_out_ : state_.last(); }
  const sim::SimModel& sim_model() const { return *sim_; }
  /// The same, shared (a planner's collision checker keeps it).
  std::shared_ptr<const sim::SimModel> shared_sim_model() const { return sim_; }
  std::shared_ptr<const model::RobotModel> shared_robot() const { return robot_; }
  const sim::WorldState& world() const { return *world_; }
  int ticks() const { return ticks_; }
  /// Wall time of the last tick's parts, s: the mapping (IK included) and the world (physics,
  /// grasps, events).
  double last_mapping_seconds() const { return mapping_seconds_; }
  double last_world_seconds() const { return world_seconds_; }
  double rate() const { return options_.rate; }

  /// One line for a person: `grasp_begin  right  cup`.
  std::string Describe(const sim::Event& e) const;
  std::string Describe(const embody::Event& e) const;
  /// One JSON object (no newline), the same fields by name.
  std::string ToJson(const sim::Event& e) const;
  std::string ToJson(const embody::Event& e) const;
  /// The person's calibration as a JSON object (eye_height, arm_length, and the body_scale and
  /// body_centre it set); empty before there is one.
  std::string CalibrationJson() const;

 private:
  Session() = default;
  SessionOptions options_;
  std::shared_ptr<const model::RobotModel> robot_;
  std::shared_ptr<const embody::BodyMapping> mapping_;
  embody::MappingState state_;
  std::shared_ptr<const sim::SimModel> sim_;
  std::unique_ptr<sim::WorldState> world_;
  int ticks_ = 0;
  double mapping_seconds_ = 0, world_seconds_ = 0;
  bool mapped_ = false, driven_ = false;
  std::vector<double> hold_q_;
  embody::BodyOutput driven_out_;                    // Drive()'s command, sized once
  std::vector<double> drive_q_;                      // Drive()'s q within the limits
  std::unique_ptr<kinematics::KinematicsData> fk_;   // for Drive()'s tool poses
  std::vector<embody::Event> no_events_;
  // What a person may reach for (the mapping's points of interest), gathered each tick.
  void GatherInterest();
  std::vector<Eigen::Vector3d> interest_;
  std::vector<Eigen::Vector3d> task_places_;        // the world task's places, world frame
  std::vector<int> moving_parts_;                   // furniture links a joint moves (drawer, handle)
  std::unique_ptr<kinematics::KinematicsData> furniture_fk_;
  std::vector<double> furniture_q_;
};

}  // namespace deimos::session
