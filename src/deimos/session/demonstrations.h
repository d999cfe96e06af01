#pragma once
/// @file
/// Demonstrations from the scripted person: a set of pick-and-place episodes with the variety
/// a real group of people has (body height, where they stand, which hand, how they approach
/// and grasp), objects spawned at random on the task's source surface. Inside the robot (the
/// default) the person reacts to what the body shows, as a person would: when the base bumps
/// into the furniture they step back, when the gripper detaches they step closer and try
/// again. With `hands_only` the same person ignores the robot (what a hands-only VR system
/// records). The person model is documented in docs/learning.md; it knows the world's task
/// and the objects' shapes, nothing of the executor.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/session/session.h"

namespace deimos::session {

/// How people behave (docs/learning.md: the human-behaviour model). Distances in metres.
struct PersonModel {
  double height_min = 1.55, height_max = 1.95;  ///< uniform
  double right_handed = 0.85;                   ///< share of people who use the right hand
  double eyes_to_edge_min = 0.18, eyes_to_edge_max = 0.32;  ///< where a person stands: eyes behind the surface's edge
  double lateral_min = 0.10, lateral_max = 0.25;  ///< the object this far to the side of the hand in use
  double pregrasp_min = 0.10, pregrasp_max = 0.18;  ///< hand above the grasp before going down
  double lift_min = 0.10, lift_max = 0.20;
  double approach_tilt = 0.12;  ///< rad, random tilt of the way down
  double grip_yaw = 0.25;       ///< rad, random turn of the hand about the vertical
  /// A hand (three fingers or more) holds an object round its side up to this radius (m), a
  /// wider open one by its rim; the side grasp this high above the object's foot.
  double hand_wrap_max_radius = 0.06, hand_wrap_height = 0.09;
  /// Where the robot has no room to stand (a stool, a bin: its base `room_gap` short of the
  /// edge touches something), the person stands `sidestep`, then twice that, ... up to
  /// `sidestep_max` along the edge, either way, the nearest first.
  double room_gap = 0.12, sidestep = 0.1, sidestep_max = 0.5;
  double approach_from = 0.5;   ///< m further back than where they stand, where they come in from (less by a wall)
  /// Coming in to a surface, hands that hold nothing are held at least `hands_over` above its
  /// height and no further than `hands_in` in front of the body.
  double hands_over = 0.08, hands_in = 0.20;
  double step_back = 0.05;      ///< steps coming in to a surface inside the robot
  double bump_back = 0.08;      ///< back off this far when the robot's base bumps into furniture
  /// Bumped while reaching only by something beside the body (a shoulder against the stool by
  /// the shelf, not the surface itself), the person steps `sidestep` along the edge away from
  /// it instead of backing off, where the base has room there.
  bool step_away_beside = true;
  double step_closer = 0.06;    ///< when the gripper detaches
  int max_retries = 4;          ///< corrections per reach
  /// Still detached after those, the person rises on tiptoe (m their eyes go up; the robot's
  /// torso follows them) and reaches again, and stands down when the hand comes back to rest:
  /// a short person putting a bowl on a high shelf. 0: never.
  double tiptoe = 0.07;
  double torso_wait = 8.0;  ///< s at most that the person on tiptoe waits for the robot's torso to rise
  /// Still detached, a person who stands turned to the object (the robot's base turned with
  /// them, its front corner at the edge) turns square to the surface, comes in as far as the
  /// base lets them and reaches again.
  bool square_up = true;
  /// Still detached over the target (beyond the arm's reach from anywhere the robot can stand),
  /// the person draws the hand back towards the body `draw_back` at a time, up to
  /// `draw_back_max`, until the gripper is on it again, and puts the object down there (nearer
  /// than its place) rather than letting go of it where the robot's gripper is not. 0: never.
  /// Never so far that the object's middle would come nearer the surface's edge than
  /// `draw_back_inside` (m): drawn back over the edge, it would be let go over the floor.
  double draw_back = 0.03, draw_back_max = 0.30, draw_back_inside = 0.08;
  /// Let go, the hand goes away as it came (up from a rim; inside the robot only as far as the
  /// gripper follows it), then `leave_back` (m) back towards the body before it comes to rest.
  double leave_back = 0.15;
  /// A grasp that closes on nothing is tried again this many times, where the object is then
  /// (the first time 1 cm lower).
  int grasp_retries = 2;
  /// Walking from one surface to another, a person walks round what stands in the robot's way
  /// (the straight walk would take its base or arms through it) this far from everything,
  /// backing away from a surface up to `walk_backoff` before turning, and pauses `walk_pause`
  /// (s) at each turn of the way.
  double walk_clearance = 0.05, walk_backoff = 1.0, walk_pause = 0.1;
  /// After the lift, inside the robot, the object is carried at most this far in front of the
  /// body (m; the hand's height kept), as a person carries a bowl across a kitchen.
  double carry_in = 0.40;
  /// Putting down, the person watches the object: still more than `set_down_gap` above where
  /// it stands on the target (it slipped in the hand, the hand stopped short), they lower it by
  /// the difference, up to `set_down_max` in all, before letting go.
  double set_down_gap = 0.004, set_down_max = 0.03;
  /// Over the target, an object more than `line_up` (m, horizontally) from its place is moved
  /// over it before it is lowered.
  double line_up = 0.01;
  bool walk_round = true;  ///< false: straight, through what is in the way (the person before issue 30)
};

struct DemoOptions {
  std::vector<std::string> objects;  ///< empty: the task's
  int per_object = 10;
  std::uint64_t seed = 1;
  bool hands_only = false;
  std::string task;  ///< the episodes' task label; empty: the world task's name (+ "-hands-only")
  double spawn_jitter = 0.10;  ///< m, uniform in x and y on the source surface (yaw random where it does not matter)
  PersonModel person;
};

/// One episode made.
struct DemoEpisode {
  std::int64_t id = 0;
  std::string object;
  double height = 0;
  std::string hand;
  int corrections = 0;  ///< steps back or closer, and retries
  int walks_round = 0;  ///< walks that went round something in the way (PersonModel::walk_round)
  bool placed = false;  ///< the object came to rest on the target surface
  /// The gripper was detached from the hand when the person let go (the robot could not have
  /// put it there), and how far short of its place the person put the object instead, having
  /// drawn the hand back until the gripper was on it again (PersonModel::draw_back; m, 0: not).
  bool released_detached = false;
  double drawn_back = 0;
};

/// Records `options.per_object` episodes per object into the store at `where` (SQLite file or
/// PostgreSQL URL). Deterministic for a seed. `progress(done, total)` after each episode.
/// Errors: the world has no task, an object it does not have, the store cannot be opened.
Result<std::vector<DemoEpisode>> GenerateDemos(std::shared_ptr<const model::RobotModel> robot,
                                               const embody::RobotProfile& profile, const sim::WorldModel& world,
                                               const std::string& where, const DemoOptions& options,
                                               const std::function<void(int, int)>& progress = {});

/// The world with the task's objects spawned at random (seeded) on the source surface: within
/// `jitter` of where the world puts them, apart from each other, turned at random when upright.
sim::WorldModel Scatter(const sim::WorldModel& world, std::uint64_t seed, double jitter,
                        const std::vector<std::string>& objects = {});

}  // namespace deimos::session
