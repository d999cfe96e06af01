#pragma once
/// @file
/// What an episode is (docs/recording.md): its metadata, one frame per tick, and the events.
/// Plain data, no engine types: the record module depends on common only; the server fills
/// these from its session.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace deimos::record {

struct EpisodeInfo {
  std::int64_t id = 0;          ///< assigned by the store
  std::string robot, profile, world, task;
  std::string software;         ///< e.g. "deimos 0.1.0"
  double rate = 90;             ///< ticks per second
  double started = 0, ended = 0;  ///< wall clock, s since the Unix epoch (ended 0 while recording)
  std::string calibration;      ///< JSON: the operator's eye height and arm length, if measured
  std::vector<std::string> dofs;       ///< the robot's DOF names: the order of Frame::q
  std::vector<std::string> links;      ///< the robot's link names: the order of derived link poses
  std::vector<std::string> objects;    ///< object names: the order of Frame::objects
  std::vector<std::string> furniture_dofs;  ///< the order of Frame::furniture_q
  std::vector<std::string> arms;       ///< arm names: the order of Frame::arms
  std::string robot_urdf;       ///< the robot's URDF file, to derive link poses later
  /// The world file it was recorded in (as the recorder was given it, made absolute) and that
  /// world's content hash (sim::WorldModel::content_hash): learning judges the episode in that
  /// world, and knows when the file has changed since. Empty in episodes of schema 2 and before.
  std::string world_file, world_hash;
  bool complete = false;        ///< ended cleanly (false: still recording, or cut off)
  /// The pseudonym the person chose (the leaderboard's name); empty: none given.
  std::string player;
  /// How the attempt at the task ended, judged by the simulation (EpisodeStore::EndEpisode):
  /// "success", "unfinished" (left or reset before it was done), or empty (not judged: a
  /// recording without a task attempt, the robot's own runs, an episode cut off).
  std::string outcome;
  std::string score;            ///< JSON: time, detaches, collisions, drops, placed (with an outcome)
  std::int64_t frames = 0;      ///< filled by List()/Get()
  std::int64_t events = 0;
};

/// A pose as stored: x, y, z, qx, qy, qz, qw.
using Pose7 = std::array<double, 7>;

struct ArmFrame {
  bool attached = true;
  double error = 0;        ///< m
  Pose7 target{};          ///< where the hand puts the tool (world)
  double gripper = 0;      ///< 0 open .. 1 closed, as simulated
  int holding = -1;        ///< object index, -1 none
};

/// One tick. `input` is the operator's input as the mapping saw it, flattened (layout in
/// docs/recording.md: head pose, then per hand connected, pose, trigger, grip, stick x/y,
/// a, b, stick press).
struct Frame {
  std::int64_t tick = 0;
  double t = 0;  ///< simulation time, s
  std::vector<double> input;
  Pose7 base{};
  std::vector<double> q;
  std::vector<Pose7> objects;
  std::vector<double> furniture_q;
  std::vector<ArmFrame> arms;
};

struct EventRecord {
  double t = 0;
  std::string kind;     ///< grasp_begin, support_end, detached, ...
  std::string subject;  ///< the object, arm or robot link it is about ("" if none)
  std::string other;    ///< the surface, gripper or furniture link ("" if none)
  double value = 0;     ///< depth, fall height, limit
  std::string json;     ///< the whole event as the server's protocol writes it
};

}  // namespace deimos::record
