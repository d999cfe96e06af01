#pragma once
/// @file
/// A MuJoCo 2.2.2 simulation of a WorldModel, as a description and a state (MuJoCo's own
/// mjModel/mjData split): `SimModel` is built once from the world (and a robot with its
/// grippers), validated and immutable, and can be shared; `WorldState` is one running world
/// (one per session), stepped at a fixed rate. MuJoCo's headers stay inside sim/.
///
/// The robot is kinematic: each tick it goes where the mapping says (see SetRobotTarget), so it
/// pushes what it touches and nothing pushes it. What a gripper holds becomes part of it (see
/// GripperSpec): held exactly at the relative pose it had when the fingers closed on it.

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/sim/mjcf.h"
#include "deimos/sim/world.h"

struct mjModel_;
struct mjData_;

namespace deimos::sim {

/// A gripper of the robot: the model DOFs its trigger drives and their open and closed values
/// (the trigger moves them linearly from open to closed). Its fingers are found from the model:
/// each subtree moved by these DOFs (mimic joints included); the palm is the nearest link above
/// all of them (a parallel gripper's fingers hang from it directly, a hand's from links of their own).
struct GripperSpec {
  std::string name;            ///< e.g. "right"
  std::vector<int> dofs;       ///< indices into the robot's q
  std::vector<double> open;    ///< per DOF
  std::vector<double> closed;  ///< per DOF
};

struct SimOptions {
  MjcfOptions mjcf;
  /// A grasp is let go when the trigger opens this far (fraction of the gripper's range) past
  /// where the fingers stopped on the object.
  double release_margin = 0.05;
  /// An object released above its next support by more than this was dropped (m).
  double drop_height = 0.03;
  /// An object touching world geometry below this height is on the floor (m; the floor is z = 0).
  double floor_height = 0.02;
  /// A support ends when its contact has been gone this long (s): a settling object rocks.
  double support_debounce = 0.1;
  /// A gripper closing on a moving part of the furniture (a drawer's handle, a door) holds it
  /// by a spring between the fingers and the grasped point: stiffness (N/m), damping
  /// (N s/m), the largest force (N), and how far the point may lag before it slips out (m).
  double furniture_grip_stiffness = 2000;
  double furniture_grip_damping = 120;
  double furniture_grip_max_force = 150;
  double furniture_grip_slip = 0.05;
  /// A joint of the furniture whose URDF has no <dynamics> (the IAI kitchen's doors and
  /// drawers) is held where it is, as a real door's hinges and a drawer's runners hold it: dry
  /// friction (MuJoCo's frictionloss) of `furniture_hold` times the largest load gravity puts on
  /// it anywhere in its range (N m about a hinge: the mass it carries times its centre's distance
  /// from the axis; N along a slide: that mass's weight along it), at least
  /// `furniture_min_friction` (N m or N), and viscous damping `furniture_damping` (N m s/rad or
  /// N s/m). A gripper pulling its handle (up to furniture_grip_max_force) still opens it. A
  /// joint with <dynamics> keeps what the URDF says.
  double furniture_hold = 2.0;
  double furniture_min_friction = 1.0;
  double furniture_damping = 2.0;
  /// A tick in which nothing can happen is not stepped, as bodies at rest sleep in Box2D or
  /// PhysX: every object and moving part at rest, no furniture held, and the robot and what it
  /// holds at least `sleep_margin` (m) from every body at rest, what it holds also from the
  /// furniture. Time advances, the robot and what it holds move, and the events are found, as in
  /// any tick. False: every tick is stepped.
  bool sleep = true;
  double sleep_margin = 0.05;
  /// The robot is kinematic: it does not yield, and an object caught between it and the
  /// furniture is pushed out at whatever speed the solver finds (and the solver can diverge), as
  /// PhysX's maxDepenetrationVelocity exists to stop. The speed of a free object's centre of
  /// mass is capped at about this after each physics step (m/s, within 1-2 %; its spin scaled
  /// alike; an object falling from a 1 m counter lands at 4.4 m/s). 0: no cap.
  double max_object_speed = 6.0;
};

/// What changed during a Step(), in a stable order.
enum class EventType {
  kCollisionBegin,  ///< a robot link started touching a furniture link
  kCollisionEnd,
  kSupportBegin,    ///< an object came to rest on a furniture link (or on another object)
  kSupportEnd,      ///< ... and left it
  kGraspBegin,      ///< a gripper's fingers closed on an object (or a moving furniture link): it is held
  kGraspEnd,        ///< the gripper opened and let it go (or a furniture link slipped out)
  kDropped,         ///< a released object fell more than SimOptions::drop_height before landing
  kFellToFloor,     ///< an object reached the floor
  /// The physics diverged in a step (MuJoCo's bad acceleration, which would reset the whole
  /// world to its start): the step was undone, the objects stopped where they were, time goes on.
  /// `object`: the fastest object before it, if any.
  kPhysicsRecovered,
};
std::string_view ToString(EventType type);

struct Event {
  EventType type;
  double time = 0;          ///< s, simulation time
  int robot_link = -1;      ///< collisions
  int furniture_link = -1;  ///< collisions; supports on furniture; grasps of furniture (a handle)
  int object = -1;          ///< supports, grasps, drops: the object
  int on_object = -1;       ///< supports: the object it rests on, if not furniture
  int gripper = -1;         ///< grasps
  double value = 0;         ///< collisions: deepest penetration (m); drops: fall height (m)
};

/// A robot part touching the furniture: which robot link and which furniture link, and how
/// deep (m, positive = penetrating).
struct RobotContact {
  int robot_link = -1;
  int furniture_link = -1;
  double depth = 0;
};

class SimModel {
 public:
  /// Generates the MJCF and loads it. Errors: MuJoCo's compile errors, a gripper whose DOFs
  /// are out of range or move fewer than two fingers.
  static Result<std::shared_ptr<const SimModel>> Create(const WorldModel& world,
                                                        std::shared_ptr<const model::RobotModel> robot = nullptr,
                                                        std::vector<GripperSpec> grippers = {},
                                                        const SimOptions& options = {});
  ~SimModel();
  SimModel(const SimModel&) = delete;
  SimModel& operator=(const SimModel&) = delete;

  const WorldModel& world() const { return world_; }
  /// The robot, or null.
  const model::RobotModel* robot() const { return robot_.get(); }
  const SimOptions& options() const { return options_; }
  int num_objects() const { return static_cast<int>(object_body_.size()); }
  int num_grippers() const { return static_cast<int>(grippers_.size()); }
  const GripperSpec& gripper(int g) const { return grippers_.at(g).spec; }
  /// The robot link the fingers of gripper `g` hang from.
  int palm_link(int g) const { return grippers_.at(g).palm_link; }
  /// How many fingers gripper `g` moves: 2 for a parallel gripper, 5 for TIAGo's Hey5 hand.
  int num_fingers(int g) const { return grippers_.at(g).num_fingers; }
  /// The generated MJCF.
  const std::string& mjcf() const { return mjcf_; }
  double timestep() const;

 private:
  friend class WorldState;
  friend class CollisionChecker;
  SimModel() = default;
  void FindStaticGeoms();

  WorldModel world_;
  SimOptions options_;
  std::shared_ptr<const model::RobotModel> robot_;
  mjModel_* model_ = nullptr;
  std::string mjcf_;
  std::string furniture_prefix_;
  std::vector<int> link_body_, link_mocap_;  // per robot link, -1 if none (the root has no mocap body)
  int base_qpos_[3] = {-1, -1, -1}, base_dof_[3] = {-1, -1, -1};  // the root's x, y, yaw joints
  std::vector<int> dof_gripper_;             // per robot DOF: the gripper it drives, or -1
  std::vector<int> robot_geoms_;             // MuJoCo geoms of the robot's mocap bodies
  struct StaticGeom {
    int geom;
    Eigen::Vector3d lo, hi;  // world bounding box
  };
  std::vector<StaticGeom> static_geoms_;  // furniture that never moves (MuJoCo skips it against mocap bodies)
  std::vector<int> mover_geoms_;   // the robot's geoms (base and mocap bodies): what may wake a body at rest
  std::vector<int> physics_geoms_; // the objects' and the moving parts' geoms: what physics moves
  std::vector<std::vector<int>> object_geoms_;  // per object
  std::vector<int> body_robot_link_, body_furniture_link_, body_object_;  // per MuJoCo body, -1 if none
  std::vector<int> geom_robot_link_;  // per MuJoCo geom: the robot link it belongs to (the base body carries several)
  std::vector<int> body_gripper_, body_finger_;  // per MuJoCo body: gripper and finger, -1 if none
  std::vector<int> body_part_;  // per furniture body: the body of the moving part it belongs to, -1 if static
  std::vector<int> object_body_, object_qpos_, object_dof_;
  std::vector<int> furniture_dof_qpos_;  // per furniture DOF: its MuJoCo qpos address, -1 if absent
  struct Gripper {
    GripperSpec spec;
    int palm_link = -1;
    int num_fingers = 0;
    /// A hand's (three fingers or more, its palm with geometry): the palm's slot among the
    /// fingers, num_fingers; -1 for a parallel gripper.
    int palm_slot = -1;
  };
  std::vector<Gripper> grippers_;
};

/// One running world: MuJoCo's state, the robot's command, what each gripper holds, and the
/// events of the last step. Sized from its SimModel; Step() does not allocate.
class WorldState {
 public:
  /// The world at its spawn state, with the robot at world().X_WB_start in its zero configuration.
  explicit WorldState(std::shared_ptr<const SimModel> model);
  ~WorldState();
  WorldState(const WorldState&) = delete;
  WorldState& operator=(const WorldState&) = delete;

  const SimModel& model() const { return *model_; }

  /// The robot's pose for the next Step(): base in the world and the model configuration (size
  /// robot.num_dofs()). Step() moves it there linearly over its physics steps, kinematically
  /// (positions and velocities are set). A gripper holding an object cannot close further than
  /// where its fingers stopped; opening it by SimOptions::release_margin, or all the way, lets
  /// the object go.
  /// @throws std::invalid_argument without a robot, or for a wrong size or non-finite values.
  void SetRobotTarget(const RigidTransform& X_WB, std::span<const double> q);
  /// Puts the robot there at once, at rest (a world's start: a robot standing in its rest
  /// posture, not in its zero configuration with the arms through the furniture). Nothing held.
  /// @throws std::invalid_argument as SetRobotTarget.
  void PlaceRobot(const RigidTransform& X_WB, std::span<const double> q);

  /// Advances by `seconds` in physics steps (MjcfOptions::timestep each). Never allocates.
  void Step(double seconds);
  /// Back to the spawn state, nothing held.
  void Reset();
  /// Steps that Step() did not simulate since the start (or Reset) because nothing could
  /// happen in them (SimOptions::sleep), and all steps.
  long slept_steps() const { return slept_steps_; }
  long steps() const { return steps_; }
  double time() const;

  /// The events of the last Step() (cleared by each Step).
  const std::vector<Event>& events() const { return events_; }
  /// The robot–furniture contacts of the last Step (deepest per link pair): with the moving
  /// parts, at any of its physics steps (a knock shorter than a tick counts); with static
  /// furniture, at its end. Does not allocate once `out` has grown.
  void RobotFurnitureContacts(std::vector<RobotContact>& out) const;

  /// World pose of robot link `l` as MuJoCo has it after the last step (for checks: a
  /// recording derives link poses from the configuration by our own FK).
  RigidTransform RobotLinkPose(int l) const;
  /// World pose of object `i` (in WorldModel::objects order).
  RigidTransform ObjectPose(int i) const;
  /// Linear speed of object `i`, m/s.
  double ObjectSpeed(int i) const;
  /// The object gripper `g` holds, or -1.
  int held_object(int g) const { return held_.at(g).object; }
  /// The pose of what gripper `g` holds in its palm link's frame (identity when it holds no object).
  RigidTransform HeldPose(int g) const { return held_.at(g).object >= 0 ? held_.at(g).X_PO : RigidTransform::Identity(); }
  /// The furniture link gripper `g` holds (e.g. a drawer handle), or -1.
  int held_furniture(int g) const { return held_.at(g).furniture_link; }
  /// How gripper `g` holds what it holds, from the contacts of the last step.
  struct Grip {
    int fingers_touching = 0;  ///< fingers (and a hand's palm) in contact with the held object or part
    double depth = 0;          ///< deepest finger penetration into it, m
    double closure = 0;        ///< 0 open .. 1 closed: where the fingers are
  };
  Grip GripOf(int g) const;
  /// The gripper holding object `i`, or -1.
  int holder(int i) const;
  /// The surface object `i` rests on: a furniture link (first) or an object (second), -1 if none.
  std::pair<int, int> support(int i) const;
  /// What MuJoCo warned about since the start (or Reset), one line per kind with its count and
  /// the first time, e.g. `too many contacts (MjcfOptions::max_contacts): 12 times since 3.2 s`.
  /// MuJoCo's own printing is switched off; these are the warnings. Allocates.
  std::vector<std::string> Warnings() const;
  /// The furniture's configuration (its model's DOF order: the drawer, doors). Does not
  /// allocate once `q` has grown.
  void FurnitureConfiguration(std::vector<double>& q) const;
  /// Position of a furniture joint (e.g. the drawer), or NaN if there is none of that name.
  double JointPosition(const std::string& joint) const;
  /// The robot's configuration as simulated (the command, with held grippers stopped at their
  /// object), size robot.num_dofs().
  std::span<const double> robot_q() const { return q_to_; }
  /// The robot's base pose as simulated.
  const RigidTransform& X_WB() const { return X_WB_to_; }

 private:
  friend class CollisionChecker;
  void ApplyRobot(double s);  // robot at fraction s of the way from the last to the target pose
  void StaticContacts();      // robot against the furniture (static and moving), into contacts_
  void PartContacts(std::vector<RobotContact>& out) const;  // robot against moving parts, MuJoCo's contacts now
  void PlaceHeld(double dt);  // held objects follow their palms (needs current kinematics)
  void PullFurniture(double dt);  // held furniture is pulled towards the palm (needs current kinematics)
  void DetectGrasps(double s);
  void Release(int g);
  void UpdateEvents();
  bool NothingCanHappen();  // this tick (SetRobotTarget's) may sleep; moves the robot to its target
  void PutObject(int o, const Eigen::Vector3d& p, const Eigen::Quaterniond& q);  // its free joint's qpos
  double Closure(int g, std::span<const double> q) const;  // 0 open .. 1 closed

  std::shared_ptr<const SimModel> model_;
  mjModel_* m_ = nullptr;
  mjData_* data_ = nullptr;
  RigidTransform X_WB_from_ = RigidTransform::Identity(), X_WB_to_ = RigidTransform::Identity();
  std::vector<double> q_from_, q_to_, q_step_;  // robot DOFs: last tick's, this tick's, this physics step's
  std::unique_ptr<kinematics::KinematicsData> fk_;  // the robot at this physics step
  std::vector<unsigned char> narrow_;              // scratch for MuJoCo's narrow phase (mjContact[])
  struct Held {
    int object = -1;
    int furniture_link = -1, furniture_body = -1;  // or a moving part of the furniture
    Eigen::Vector3d p_PQ = Eigen::Vector3d::Zero(), p_FQ = Eigen::Vector3d::Zero();  // grasped point Q in palm and part
    Eigen::Vector3d p_WQ_target_last = Eigen::Vector3d::Zero(), p_WQ_last = Eigen::Vector3d::Zero();
    bool holding() const { return object >= 0 || furniture_link >= 0; }
    double closure = 0;        // where the fingers stopped
    double closure_from = 0, closure_to = 0;  // this tick's command
    bool release = false;      // let go at the start of the next Step
    RigidTransform X_PO = RigidTransform::Identity();  // object in the palm
    double velocity[6] = {0, 0, 0, 0, 0, 0};  // its free-joint velocity on the last physics step
    Eigen::Vector3d p_WO_last = Eigen::Vector3d::Zero();  // where it was put on the last physics step
    Eigen::Quaterniond q_WO_last = Eigen::Quaterniond::Identity();
  };
  std::vector<Held> held_;
  std::vector<int> finger_touch_;  // scratch: per finger of the gripper being checked, the object touched
  std::vector<Eigen::Vector3d> finger_push_;  // scratch: per finger, the contact normal into that object
  std::vector<Event> events_;
  std::vector<RobotContact> contacts_, previous_contacts_;
  std::vector<RobotContact> part_contacts_;  // against moving parts, at the tick's earlier physics steps
  struct Support {
    int object, furniture_link, on_object;
    double last_seen = 0;  // s
    bool operator==(const Support& o) const {
      return object == o.object && furniture_link == o.furniture_link && on_object == o.on_object;
    }
  };
  std::vector<Support> supports_, seen_;  // confirmed; touching in this step
  std::vector<double> released_height_;  // per object: height at release while it is falling, NaN otherwise
  std::vector<bool> on_floor_;
  bool pulled_ = false;  // forces were applied on the last Step
  long slept_steps_ = 0, steps_ = 0;
  struct Box {
    int geom;
    Eigen::Vector3d lo, hi;
    Eigen::Vector3d p;  // the geom's pose (a mover's at the last tick's end)
    Eigen::Matrix3d R;
  };
  std::vector<Box> movers_, resting_;  // scratch of NothingCanHappen
  std::vector<double> tick_qvel_;  // the velocities at the last Step's start (NothingCanHappen)
  double tick_seconds_ = 0;        // its length; 0 after a Reset
  double warning_time_[8] = {-1, -1, -1, -1, -1, -1, -1, -1};  // first time of each MuJoCo warning kind
  std::vector<double> good_qpos_, good_qvel_;  // after the last good physics step (RecoverStep)
  // After each physics step: speeds capped (SimOptions::max_object_speed); a step that diverged
  // undone (kPhysicsRecovered).
  void CapSpeeds();
  void RecoverStep(double time_before, double s);
  void KeepGoodState();
  void StopBodies(bool held_too);  // objects (not held, unless held_too) and moving parts at rest
};

}  // namespace deimos::sim
