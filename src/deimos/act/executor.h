#pragma once
/// @file
/// The autonomous executor: the robot alone does a world's task (sim::Task: every object from
/// one surface to its place on another) with a skill model, as a session::Commander — it moves
/// only through the per-tick base and joint commands a person's body mapping uses, within the
/// joint limits and velocity limits.
///
/// Per object: choose a base pose (candidates from the skill model in the current object
/// frame, or a heuristic sampler; a candidate whose robot collides or from which IK cannot
/// reach the pre-grasp, grasp and lift is rejected, and every one tried is counted), drive there
/// on a collision-free path, move the arm with OMPL, approach, close the gripper (the
/// simulation's own grasp), lift, carry, place, open, retreat; verify each step from the
/// simulation. The robot knows the objects' true poses from the simulation. Every decision and
/// failure is an event with its reason (`act` annotations in the episode).

#include <memory>
#include <string>
#include <vector>

#include "deimos/act/planning.h"
#include "deimos/kinematics/ik.h"
#include "deimos/learn/skill_model.h"
#include "deimos/session/tick.h"

namespace deimos::act {

enum class BasePoses {
  kSkills,     ///< the skill model's candidates, most typical first, then samples of its fit
  kHeuristic,  ///< no episodes: poses facing the surface's edge, just clear of it, the object in front
};

struct ExecutorOptions {
  BasePoses base_poses = BasePoses::kSkills;
  int max_base_candidates = 40;  ///< per object and stage, before "no base pose found"
  /// The same for the heuristic sampler, which needs many more (the 2020 reference: 22–57).
  int max_heuristic_candidates = 200;
  double pregrasp = 0.10;        ///< m back along the approach before the grasp
  double place_clearance = 0.01; ///< m above the surface where the object is let go
  double place_above = 0.08;     ///< m above that, the pre-place
  /// A place out of reach at the target's torso height is tried with the torso raised, in this
  /// many steps up to its upper limit (0: never).
  int torso_raises = 2;
  /// The same for a grasp out of reach at the source's torso height (0: never). The torso comes
  /// down again at the target with the object first lifted by as much (Descend).
  int fetch_torso_raises = 2;
  double retreat = 0.10;         ///< m up after letting go
  /// m the carried object's bottom clears a target surface higher than the source by (it is
  /// lifted that much higher than the demonstrations lifted it, where the arm reaches).
  double carry_clearance = 0.06;
  /// Lifted less than that (the higher lift blocked under a shelf's board above the source), the
  /// object is raised to it before the drive to the target, drawn towards the base first where
  /// it must come out from under something (Executor's RaiseCarried).
  bool raise_carried = true;
  double settle = 0.4;           ///< s the gripper holds still after closing or opening
  double base_margin = 0.01;     ///< m of clearance the robot keeps from furniture at a base pose and driving
  /// A candidate where the robot's body (its base, torso, head, shoulders) would stand in the
  /// furniture, a table's leg or top, a plinth, is moved to the nearest poses where it stands
  /// free, one mostly back from the edge and one along it either way (each a candidate tried),
  /// in steps of `clear_step` m, at most `clear_max` m (0: never; it is rejected).
  double clear_step = 0.03, clear_max = 0.24;
  /// Where an arm that does nothing touches something beside the work area in the travel
  /// posture, it is folded in over the base: the tool this far in front of its shoulder and
  /// below it (m; the first pair the arm reaches, short of the footprint's front).
  std::vector<double> tuck_ahead{0.25, 0.20, 0.30}, tuck_below{0.30, 0.25, 0.35, 0.20};
  /// Where the folded arm still touches the target's furniture at a delivery candidate, the base
  /// steps straight back from the edge (`clear_step` at a time, at most `clear_max`) to where it
  /// does not, instead of the candidate being rejected.
  bool back_idle = true;
  /// After a delivery, the base also backs out (as for the travel posture, at most 0.6 m) until
  /// the arms folded would be clear where it stands, so that the next fetch can fold the arm it
  /// does not use before its drive.
  bool back_out_folded = true;
  BaseLimits base;
  BasePlanOptions base_plan;
  ArmPlanOptions arm_plan;
  std::uint64_t seed = 1;
  /// The order to fetch in (object names); empty: the task's order.
  std::vector<std::string> objects;
};

/// A decision or a failure, with its reason; `what` is one of: base_pose (chosen), base_rejected,
/// no_base_pose, no_base_path, arm_unreachable, planning_failed, grasped, grasp_missed, dropped,
/// released, placed, placed_out_of_place, collision, done.
struct ActEvent {
  double time = 0;     ///< s, simulation
  std::string object;  ///< "" for the task
  std::string stage;   ///< "fetch", "deliver", "task"
  std::string what;
  std::string reason;  ///< for failures and rejections; for a base_pose moved clear of furniture, by how much and of what
  int tried = 0;       ///< base candidates tried so far in this stage
  double x = 0, y = 0, yaw = 0;  ///< base_pose / base_rejected: the candidate (world)
  std::string ToJson() const;
};

/// What happened to one object.
struct ObjectRun {
  std::string object;
  bool fetched = false;     ///< grasped and lifted
  bool released = false;    ///< let go at its place
  std::string failure_stage, failure;  ///< "" when it went through
  int fetch_candidates = 0, deliver_candidates = 0;  ///< base candidates tried
  int ik_calls = 0;
  std::vector<double> plan_seconds;  ///< each arm planning query
  double sim_start = 0, sim_end = 0;  ///< s
  double wall_seconds = 0;            ///< planning and ticking
};

class Executor final : public session::Commander {
 public:
  /// Errors: the world has no task, the skill model lacks an object of it, an arm it names is
  /// not in the profile, a chain cannot be built.
  static Result<std::unique_ptr<Executor>> Create(const session::Session& session, const learn::SkillModel& skills,
                                                  ExecutorOptions options = {});
  ~Executor() override;

  void Next(const session::Session& session, session::Command& command) override;
  bool done() const override { return done_; }

  /// Moves the events since the last call, as JSON (for the episode's annotations), to `out`.
  void TakeNotes(std::vector<std::string>& out) override;
  const std::vector<ActEvent>& events() const { return events_; }
  const std::vector<ObjectRun>& runs() const { return runs_; }
  /// Collision checks and IK calls so far.
  long collision_checks() const;

 private:
  struct Impl;
  explicit Executor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  std::vector<ActEvent> events_;
  std::vector<ObjectRun> runs_;
  std::vector<std::string> notes_;
  std::vector<sim::Event> no_events_;
  bool done_ = false;
  friend struct Impl;
};

/// Runs `executor` in `session` to its end (ticks bounded by `max_seconds` of simulated time),
/// recording into `recorder` when given (the executor's events as annotations). Returns the
/// number of ticks.
int RunTask(session::Session& session, Executor& executor, record::Recorder* recorder = nullptr,
            double max_seconds = 600);

}  // namespace deimos::act
