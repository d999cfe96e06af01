#pragma once
/// @file
/// A scripted operator: a virtual person whose activities (walk to a point, look at a point,
/// reach a pose, squeeze a trigger, crouch, calibrate) produce the same OperatorInput stream a
/// headset would. It is how the mapping, the simulation and everything after them are tested
/// without a headset. Deterministic for a given person (its noise is seeded).

#include <deque>
#include <functional>

#include "deimos/common/random.h"
#include "deimos/embody/mapping.h"

namespace deimos::embody {

struct VirtualPerson {
  double height = 1.75;         ///< m; the eyes are at 0.936 of it
  double arm_length = 0.65;     ///< m, shoulder to grip
  double walking_speed = 1.0;   ///< m/s
  double turning_speed = 1.5;   ///< rad/s
  double hand_noise = 0.0005;   ///< m, standard deviation of hand and head tremor
  std::uint64_t seed = 1;
};

class ScriptedOperator {
 public:
  explicit ScriptedOperator(VirtualPerson person = {}, double rate = 90.0);

  /// Activities run one after another; each returns *this to chain them.
  /// The feet, in the stage frame; `seconds` < 0: at the person's walking and turning speeds.
  ScriptedOperator& WalkTo(double x, double y, double yaw, double seconds = -1);
  ScriptedOperator& LookAt(const Eigen::Vector3d& p_S, double duration = 0.5);
  ScriptedOperator& LookAhead(double duration = 0.3);
  /// Moves the grip of `hand` (0 left, 1 right) to X_SG (stage frame) on a minimum-jerk path.
  ScriptedOperator& Reach(int hand, const RigidTransform& X_SG, double duration = 1.0);
  /// A grip of `hand` lower than `z_min` is raised to it and brought no further in front of the
  /// body than `x_max` (m, body frame: x forward, z up from the floor); one as high stays: a
  /// person stepping up to a counter higher than their hands holds them up, in front of the chest.
  ScriptedOperator& HoldUp(int hand, double x_max, double z_min, double duration = 0.5);
  /// Brings the grip of `hand` no further in front of the body than `x_max` (m, body frame),
  /// its height and turn as they are: a person carrying something holds it near the body.
  ScriptedOperator& DrawIn(int hand, double x_max, double duration = 0.6);
  /// Brings the grip of `hand` back to its resting pose beside the body.
  ScriptedOperator& Rest(int hand, double duration = 0.8);
  ScriptedOperator& Squeeze(int hand, double trigger, double duration = 0.3);
  ScriptedOperator& Stick(int hand, const Eigen::Vector2d& stick, double duration);
  ScriptedOperator& Crouch(double eye_height, double duration = 1.0);
  /// Holds button A (push the gripper out) or B (pull it back) of `hand`.
  ScriptedOperator& Press(int hand, bool button_a, double duration = 0.2);
  ScriptedOperator& ResetArms();
  /// Stands up straight with both arms straight forward at shoulder height and calibrates:
  /// the arms raised there over `raise` s (at once when 0) and, when `lower` > 0, brought back
  /// to rest over `lower` s afterwards (both hands together).
  ScriptedOperator& Calibrate(double raise = 0, double lower = 0);
  ScriptedOperator& Wait(double duration);
  /// Labels the activities pushed after it (until the next label) with `phase`, a number the
  /// caller chooses (a benchmark's "grasp", "carry"); takes no time.
  ScriptedOperator& Phase(int phase);

  /// True when every activity has run.
  bool done() const { return queue_.empty(); }
  /// Advances one frame (1/rate s) and returns the input of that frame.
  const OperatorInput& Next();
  /// Runs every activity through `step`, one frame at a time.
  void Run(const std::function<void(const OperatorInput&)>& step);

  /// Where the person's hands rest when not reaching (grip in the body frame: x forward).
  static RigidTransform RestHand(const VirtualPerson& person, int hand);
  double eye_height() const { return eye_height_; }
  /// The label of the activity the last Next() ran (0 before any Phase()).
  int phase() const { return phase_; }
  const VirtualPerson& person() const { return person_; }

 private:
  struct Activity {
    double duration = 0;
    std::function<void(double s)> start;   // s = 0
    std::function<void(double s)> update;  // s in (0, 1]
    int phase = 0;
  };
  void Push(double duration, std::function<void(double)> start, std::function<void(double)> update);
  // Moves the grip of `hand` on a minimum-jerk path to `target` of where it is when the activity
  // starts (body frame).
  ScriptedOperator& MoveGrip(int hand, std::function<RigidTransform(const RigidTransform&)> target, double duration);
  double Noise();

  VirtualPerson person_;
  double dt_;
  double time_ = 0;
  double x_ = 0, y_ = 0, yaw_ = 0;  // feet in the stage
  double eye_height_;
  double head_yaw_ = 0, head_pitch_ = 0;  // relative to the body
  RigidTransform X_BG_[2];                // hands in the body frame
  double trigger_[2] = {0, 0};
  Eigen::Vector2d stick_[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  bool button_a_[2] = {false, false};
  bool button_b_[2] = {false, false};
  std::deque<Activity> queue_;
  double activity_time_ = 0;
  bool started_ = false;
  int next_phase_ = 0, phase_ = 0;
  bool reset_ = false, calibrate_ = false;
  SplitMix64 rng_;
  OperatorInput input_;
};

}  // namespace deimos::embody
