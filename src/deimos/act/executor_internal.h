#pragma once
/// @file
/// The executor's state and its stages, internal to act/: executor.cc has the motions every
/// stage is made of (IK, straight lines, time scaling, the torso, the gripper, arm planning),
/// creation and the tick; executor_base_poses.cc where the base stands to fetch and to deliver;
/// executor_stages.cc the stages from the approach to the release; executor_posture.cc the travel
/// posture, the torso's heights and getting back to them.

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "deimos/act/executor.h"
#include "deimos/common/random.h"

namespace deimos::act {

namespace internal {

using Clock = std::chrono::steady_clock;
inline double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

inline RigidTransform FromPlanar(const learn::Planar& p) { return YawFrame(Eigen::Vector3d(p[0], p[1], 0), p[2]); }

inline RigidTransform Lifted(const RigidTransform& X, double dz) {
  RigidTransform Y = X;
  Y.translation().z() += dz;
  return Y;
}

}  // namespace internal

struct Executor::Impl {
  enum class Stage { kStart, kFetchBase, kApproach, kClose, kLift, kDeliverBase, kDescend, kOpen, kRetreat, kRecover, kDone };

  Executor* self = nullptr;
  const session::Session* session = nullptr;
  std::shared_ptr<const model::RobotModel> robot;
  const embody::RobotProfile* profile = nullptr;
  const sim::WorldModel* world = nullptr;
  const sim::Task* task = nullptr;
  learn::SkillModel skills;
  ExecutorOptions opt;
  std::unique_ptr<sim::CollisionChecker> checker;
  std::vector<std::unique_ptr<kinematics::IkSolver>> solvers;
  std::vector<std::unique_ptr<kinematics::IkData>> ik;
  std::unique_ptr<kinematics::KinematicsData> fk;
  std::vector<double> travel_q;  // model configuration for driving: the rest posture, the torso set
  int torso_dof = -1;
  Waypoint cur;
  std::vector<Waypoint> traj;
  size_t next = 0;
  Stage stage = Stage::kStart;
  std::vector<int> order;  // world object indices
  size_t k = 0;            // into order
  int object = -1, arm = -1;
  const learn::ObjectSkill* skill = nullptr;
  const learn::GraspCandidate* grasp = nullptr;
  const sim::Placement* place = nullptr;
  double rest_height = 0;   // the object's origin above its surface when it stood there
  SplitMix64 rng{1};
  internal::Clock::time_point object_t0;
  long ik_calls = 0;

  ObjectRun setup;  // the motions before the first object
  ObjectRun& run() { return self->runs_.empty() ? setup : self->runs_.back(); }
  const sim::WorldState& state() const { return session->world(); }
  double now() const { return state().time(); }
  int gripper() const { return arm; }  // grippers are in the profile's arm order
  const kinematics::KinematicChain& chain(int a) const { return session->mapping().chain(a); }

  void Emit(ActEvent e);
  void Fail(const std::string& stage_name, const std::string& what, const std::string& reason);

  // --- kinematics -----------------------------------------------------------------------------

  // IK for arm `a` with the tool centre at X_WC, the base at X_WB and the rest of the robot at q
  // (model), seeded by the arm's configuration in q. Writes the chain configuration into out.
  bool Ik(int a, const RigidTransform& X_WB, std::span<const double> q, const RigidTransform& X_WC,
          std::vector<double>& out);

  // The tool centre of arm `a` where the current command puts it (leaves fk there).
  RigidTransform ToolNow(int a);

  std::vector<double> WithArm(std::span<const double> q, int a, const std::vector<double>& chain_q) const;

  // Waypoints along a straight line of the tool from where q puts it to X_WC_to (1 cm apart),
  // each checked against `obstacles`. False when IK fails or something collides.
  bool Line(int a, const RigidTransform& X_WB, const std::vector<double>& q, const RigidTransform& X_WC_to,
            const Obstacles& obstacles, std::vector<Waypoint>& out, std::string& why, double unchecked = 0,
            double unchecked_end = 0);

  // Appends the time-scaled motion through `path` (from the current command) to the trajectory.
  // The torso is slow (the PR2's moves 13 mm/s): it goes to its travel height in the
  // background of every motion, within its velocity limit, instead of holding the robot up.
  void Move(const std::vector<Waypoint>& path);
  void AdvanceTorso(Waypoint& w);
  // Waits until the torso is at its travel height.
  void AwaitTorso();
  bool RiseFirst(double torso);
  void Wait(double seconds);
  double torso_now = 0, torso_speed = 0.1;
  double fetch_torso = 0, deliver_torso = 0;  // the torso's targets at the source and at the target (StageTorsos)
  bool lifted_for_torso = false;  // Descend lifted the tool for a torso coming down (this object)
  bool raised_carried = false;    // RaiseCarried was tried (this object)
  bool RaiseCarried();
  void SetGripper(double closure);

  bool PlanArmTo(int a, const std::vector<double>& goal_chain, const Obstacles& obstacles, std::string& why);

  // --- base poses -------------------------------------------------------------------------------

  // Candidate base poses (world) around frame X_WF: the skill's, most typical first, then its fit's
  // samples; or, heuristically, poses facing the frame's edge, clear of it.
  std::vector<RigidTransform> Candidates(const RigidTransform& X_WF, const learn::PlanarGaussian& fit,
                                         std::vector<learn::Planar> known);
  // Candidate X_WB as it is when the robot's body (body_links, with q) is clear of the
  // furniture there; else moved in frame X_WF's plane (back from its edge, along it either way)
  // to the nearest pose within opt.clear_max where it is, at most one per direction, each with
  // how far and from what it was moved (`blocked`: what the body touched). Empty when there is none.
  std::vector<std::pair<RigidTransform, std::string>> Cleared(const RigidTransform& X_WF, const RigidTransform& X_WB,
                                                              std::span<const double> q, std::string& blocked);
  // `take` tried on each of Cleared(X_WF, X_WB, q) until one is taken (true) or `tried` reaches
  // `limit`; none: a rejection of `stage_name` counted in `tried` and `counted`.
  bool Clear(const RigidTransform& X_WF, const RigidTransform& X_WB, std::span<const double> q,
             const std::string& stage_name, int limit, int& tried, int& counted,
             const std::function<bool(const RigidTransform&, const std::string&)>& take);
  // Per robot link, 1 for what stays where it is when an arm folds: the base, the torso, the
  // head, each arm's first link (a shoulder turns in place); 0 for the rest of the arms.
  std::vector<std::uint8_t> body_links;
  std::vector<Eigen::Vector2d> clear_steps;  // Cleared's displacements (X_WF's x, y), nearest first

  // --- stages -----------------------------------------------------------------------------------

  RigidTransform GraspFrame() const;

  void StartObject();

  void FetchBase();

  // The n-th most typical grasp of the skill (its base nearest the fit's mean).
  const learn::GraspCandidate* NthTypical(size_t n);
  bool RaisedTorso(int raises, double& torso, const std::function<bool(double)>& reach) const;

  // The arm a candidate uses: the skill's; for heuristic poses, the arm on the object's side.
  int ArmIndex(const std::string& name, const RigidTransform& X_WB, const RigidTransform& X_WO) const;

  RigidTransform Pregrasp(const RigidTransform& X_WC, const RigidTransform& X_WO, const learn::GraspCandidate& g) const;

  void Approach();

  void Close();
  // The lift after a grasp by arm `a` at (X_WB, q): up as far as the demonstrations lifted (g)
  // or higher, over a target higher than the source; the first 3 cm unchecked (the fingers
  // start on the surface).
  bool LiftLine(int a, const RigidTransform& X_WB, const std::vector<double>& q, const learn::GraspCandidate& g,
                std::vector<Waypoint>& line, std::string& why);

  sim::HeldObject Held() const;

  void Lift();

  // Where the tool must be for the held object to stand at X_WO_goal's position, the arm turned
  // with the base by `turn` from how it held the object at the grasp.
  RigidTransform PlaceTool(const Eigen::Vector3d& p_WO, double turn);

  Eigen::Vector3d PlaceTarget() const;

  void DeliverBase();

  void Descend();

  void Open();

  // Back to the travel posture (after a delivery or a failure), then the next object.
  void Retreat();

  // While the robot with configuration `q` (null: the robot as it stands, its torso moving on)
  // touches the furniture (within `margin`) where the base stands, the base backs straight out,
  // 5 cm at a time, at most `max` m, the robot as it stands sliding out level. With
  // `keep_clear`, a step that would put the robot as it stands into the furniture is not taken.
  void BackOut(const std::vector<double>* q, double margin, std::span<const int> ignore, double max, bool keep_clear);

  void ToTravel();

  void TravelPosture();
  // Per arm, its chain folded in over the base (TravelPosture; empty where none was found): what
  // an arm that does nothing takes where the travel posture would put it into something beside
  // the work area (the IAI kitchen's tall cabinet beside its counter).
  std::vector<std::vector<double>> tuck_q;
  void TuckPostures(const Eigen::Matrix3d& R_BC);
  // The arm a robot link belongs to (a link of its chain or hanging from one: its gripper), or -1.
  int ArmOfLink(int link) const;
  // When `col` (the robot at X_WB with q) is an arm other than `a` touching something, that arm
  // (and any other idle one) folded instead: q changed and `col` checked again. True when q changed.
  bool TuckIdle(int a, const RigidTransform& X_WB, std::vector<double>& q, sim::Collision& col, const sim::HeldObject& held);
  // When `col` (the robot at X_WB with q, after TuckIdle) is still an arm other than `a`
  // touching something, the base moved straight back from frame X_WF's edge, `clear_step` at a
  // time up to `clear_max`, to the nearest pose where the robot is clear: X_WB, `col` and `moved`
  // changed. True when it was moved.
  bool BackIdle(int a, const RigidTransform& X_WF, RigidTransform& X_WB, std::span<const double> q, sim::Collision& col,
                const sim::HeldObject& held, std::string& moved);
  // Arm `a`'s chain configuration in the model configuration q (into `goal`), and whether the
  // current command already has it there (within 1e-6).
  bool ArmThere(int a, std::span<const double> q, std::vector<double>& goal) const;
  // The arms other than `a` brought (planned, at the base as it stands) to their configuration
  // in q; false with `why` when one cannot be.
  bool IdleArmsTo(int a, const std::vector<double>& q, const sim::HeldObject& held, std::string& why);

  // The torso at the source and at the target: what the demonstrations held there (the median
  // of the grasps' and of the places'), raised or lowered by how much higher this trial's surface
  // is than theirs, for a torso that slides along the vertical, within its limits. A skill file
  // that does not say its surfaces' heights gives the grasps' median for both. False: no grasp
  // to take it from.
  bool StageTorsos();

  void Recover();

  // Plans the next stage; returns when there is something to play or the task is done.
  void Plan();
};

}  // namespace deimos::act
