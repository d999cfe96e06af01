#pragma once
/// @file
/// Whether a world's task is done, judged from the simulation alone (never from what a person
/// or the robot says): per object, at rest on the task's target surface, within 5 cm of its
/// place, upright (tilt < 20°; an object that lies, a spoon, is not judged for tilt), released,
/// every gripper at least 0.1 m away, still. `deimos eval` judges its runs so; a task game
/// judges a person's episode the same way.

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "deimos/session/session.h"
#include "deimos/session/task_card.h"

namespace deimos::session {

struct PlacementVerdict {
  std::string object;
  bool placed = false;  ///< every condition holds
  /// The first condition that does not: "not released", "placed_out_of_place" (on another
  /// surface, or more than 5 cm from its place), "tipped_over", "gripper_too_close",
  /// "still_moving"; empty when placed.
  std::string reason;
  double distance = 0;  ///< m, from its place (in the surface's plane)
  double tilt = 0;      ///< rad, from how it stood at its spawn
  Eigen::Vector3d end = Eigen::Vector3d::Zero();  ///< where it is (world)
};

/// How `place` (one of the session's world's task places) stands now.
PlacementVerdict JudgePlacement(const Session& session, const sim::Placement& place);

/// How a card's place on a furniture link stands now, against where the link is now: resting
/// on that link, within the place's `within`, the rest as above.
PlacementVerdict JudgePlacement(const Session& session, const LinkPlace& place);
/// Where that place is in the world now (it moves with its link).
RigidTransform PlaceInWorld(const Session& session, const LinkPlace& place);

/// Every place of the session's world's task, in the task's order; empty without a task.
std::vector<PlacementVerdict> JudgeTask(const Session& session);

/// One attempt at the world's task (a person's, in the task game), followed tick by tick: when
/// it began, which places are done (judged every `judge_every` ticks: JudgePlacement runs the
/// robot's forward kinematics), when all were, and the score's counts.
class TaskProgress {
 public:
  /// `objects`: the world task's places that count (empty, and no `joints` or `places`: every
  /// place of the task); `places`: places on furniture links, judged after those; `joints`:
  /// goals on the furniture's joints, judged last.
  explicit TaskProgress(std::vector<std::string> objects = {}, int judge_every = 9, std::vector<JointGoal> joints = {},
                        std::vector<LinkPlace> places = {})
      : objects_(std::move(objects)), link_places_(std::move(places)), joints_(std::move(joints)), judge_every_(judge_every) {}
  /// A task card's places and joint goals.
  static TaskProgress Of(const TaskCard& card) { return TaskProgress(card.objects, 9, card.joints, card.places); }

  /// Begins (again) now: nothing counted, nothing judged yet.
  void Start(const Session& session);
  /// After a tick of a started attempt: counts its detaches, collisions begun and drops, and
  /// judges. True when the task became done at this tick (once per attempt).
  bool Update(const Session& session);

  bool started() const { return started_; }
  bool done() const { return done_at_ >= 0; }
  /// The task was done already when the attempt began (the world not reset since): it is not
  /// judged and never becomes done.
  bool already_done() const { return already_done_; }
  /// s since Start() (until done, then the time it took); 0 before Start().
  double elapsed(const Session& session) const;
  /// Per counted place, in the task's order, then per place on a link (its object's name), then per joint goal (its joint's name): placed (or
  /// reached, held still, let go) at the last judgement.
  const std::vector<std::string>& objects() const { return judged_objects_; }
  const std::vector<bool>& placed() const { return placed_; }
  int detaches() const { return detaches_; }
  int collisions() const { return collisions_; }
  int drops() const { return drops_; }
  /// {"task", "done", "seconds", "placed", "of", "detaches", "collisions", "drops"}.
  std::string ScoreJson(const Session& session) const;

 private:
  void Judge(const Session& session);

  std::vector<std::string> objects_;
  std::vector<LinkPlace> link_places_;
  std::vector<JointGoal> joints_;
  std::vector<int> joint_dofs_;    // per joint goal: its index among the furniture's DOFs
  std::vector<double> furniture_q_, last_q_;  // judged now, and at the last judgement (still?)
  int judge_every_;
  bool started_ = false, already_done_ = false;
  double started_at_ = 0, done_at_ = -1;
  int ticks_ = 0, detaches_ = 0, collisions_ = 0, drops_ = 0;
  std::vector<std::string> judged_objects_;
  size_t places_ = 0;  // of judged_objects_, the world task's places (the link places, then the joint goals follow)
  std::vector<bool> placed_;
};

}  // namespace deimos::session
