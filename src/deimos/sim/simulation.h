#pragma once
/// @file
/// A MuJoCo 2.2.2 simulation of a WorldModel. MuJoCo's headers stay inside sim/.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "deimos/kinematics/forward_kinematics.h"

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/sim/mjcf.h"
#include "deimos/sim/world.h"

struct mjModel_;
struct mjData_;

namespace deimos::sim {

class Simulation {
 public:
  /// Generates the MJCF and loads it; MuJoCo's compile errors come back as the Error.
  static Result<std::unique_ptr<Simulation>> Create(const WorldModel& world, const MjcfOptions& options = {});
  /// The same with `robot` in the world, at world.X_WB_start and its zero configuration.
  static Result<std::unique_ptr<Simulation>> Create(const WorldModel& world, std::shared_ptr<const model::RobotModel> robot,
                                                    const MjcfOptions& options = {});

  /// The robot's pose for the next Step(): base in the world and the model configuration (size
  /// robot.num_dofs()). Step() moves it there linearly over its physics steps, kinematically
  /// (positions and velocities are set), so it pushes what it touches and nothing pushes it.
  /// @throws std::invalid_argument without a robot, or for a wrong size or non-finite values.
  void SetRobotTarget(const RigidTransform& X_WB, std::span<const double> q);

  /// What changed during the last Step(), in a stable order (collisions, then supports).
  enum class EventType {
    kCollisionBegin,  ///< a robot link started touching a furniture link
    kCollisionEnd,
    kSupportBegin,    ///< an object came to rest on a furniture link (or on another object)
    kSupportEnd,      ///< ... and left it
  };
  struct Event {
    EventType type;
    double time = 0;
    int robot_link = -1;      ///< collisions
    int furniture_link = -1;  ///< collisions; supports on furniture
    int object = -1;          ///< supports: the object held up
    int on_object = -1;       ///< supports: the object it rests on, if not furniture
    double depth = 0;         ///< collisions: deepest penetration, m
  };
  /// The events of the last Step() (cleared by each Step).
  const std::vector<Event>& events() const { return events_; }
  static std::string_view ToString(EventType type);

  /// A robot part touching the furniture: which robot link and which furniture link, and how
  /// deep (m, positive = penetrating).
  struct RobotContact {
    int robot_link = -1;
    int furniture_link = -1;
    double depth = 0;
  };
  /// The robot–furniture contacts of the last step (deepest per link pair). Does not allocate
  /// once the vector has grown.
  void RobotFurnitureContacts(std::vector<RobotContact>& out) const;
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// Advances by `seconds` in physics steps. Never allocates.
  void Step(double seconds);
  /// Back to the spawn state.
  void Reset();
  double time() const;

  int num_objects() const { return static_cast<int>(object_body_.size()); }
  /// World pose of object `i` (in WorldModel::objects order).
  RigidTransform ObjectPose(int i) const;
  /// Linear speed of object `i`, m/s.
  double ObjectSpeed(int i) const;
  /// Position of a furniture joint (e.g. the drawer), or NaN if there is none of that name.
  double JointPosition(const std::string& joint) const;
  const std::string& mjcf() const { return mjcf_; }

 private:
  Simulation() = default;
  void ApplyRobot(double s);  // robot at fraction s of the way from the last to the target pose

  std::shared_ptr<const model::RobotModel> robot_;
  std::shared_ptr<const model::RobotModel> furniture_;
  struct RobotJoint {
    int model_joint;
    int qpos, dof;
  };
  std::vector<RobotJoint> robot_joints_;
  int base_qpos_[3] = {-1, -1, -1}, base_dof_[3] = {-1, -1, -1};  // base x, y, yaw joints
  std::vector<int> body_robot_link_, body_furniture_link_, body_object_;  // per MuJoCo body, -1 if none
  RigidTransform X_WB_from_ = RigidTransform::Identity(), X_WB_to_ = RigidTransform::Identity();
  std::vector<double> joint_from_, joint_to_;  // per robot joint: position (mimic applied)
  std::unique_ptr<kinematics::KinematicsData> fk_;
  void UpdateEvents();
  std::vector<Event> events_;
  std::vector<RobotContact> contacts_, previous_contacts_;
  struct Support {
    int object, furniture_link, on_object;
    bool operator==(const Support&) const = default;
  };
  std::vector<Support> supports_, previous_supports_;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  std::vector<int> object_body_;
  std::string furniture_prefix_;
  std::string mjcf_;
};

}  // namespace deimos::sim
