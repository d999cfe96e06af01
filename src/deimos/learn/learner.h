#pragma once
/// @file
/// Learning: episodes → a skill model. Every pick-and-place of every selected episode (the
/// record module finds them) becomes a grasp candidate (where the base stood in the object's
/// frame, the torso, the arm, the tool centre relative to the object, the approach direction
/// from the recorded trajectory, the lift height) and a place candidate (the base relative to
/// where the object came to rest), unless it dropped the object, detached mid-way, never
/// placed it or put it far from its target: those are told apart and left out, and the report
/// counts them by reason. Episodes from people (`deimos serve`) and from the scripted person
/// (`deimos sim --record`, `deimos demos generate`) are the same to it.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/learn/skill_model.h"
#include "deimos/record/store.h"
#include "deimos/sim/world.h"

namespace deimos::learn {

/// The robot as learning needs it: where each arm's tool centre is for a recorded configuration.
struct RobotKinematics {
  std::shared_ptr<const model::RobotModel> robot;
  struct Arm {
    std::string name;
    int tip_link = -1;
    RigidTransform X_TC = RigidTransform::Identity();
    int hand = 1;  ///< the controller it follows (0 left, 1 right): hands-only reads that hand
  };
  std::vector<Arm> arms;  ///< the recording's arm order
  int torso_dof = -1;
};

/// How free hands become robot parameters (the 2020 reference's way): the base stands
/// `feet_offset` behind the headset, level, facing where the head faces; the tool centre is the
/// hand's grip pose moved by `X_GC`.
struct HandsOnly {
  double feet_offset = 0.25;  ///< m behind the eyes
  RigidTransform X_GC = RigidTransform::Identity();
};

/// A world episodes are judged in: its task's surfaces and places, the person's stage.
struct LearnWorld {
  std::string name, hash;  ///< sim::WorldModel::name and content_hash
  sim::Task task;
  RigidTransform X_WS = RigidTransform::Identity();
};

/// The world of `file` as learning needs it (sim::LoadWorld, no collision geometry). Errors
/// name the file; a world without a task is one.
Result<LearnWorld> LoadLearnWorld(const std::filesystem::path& file,
                                  const std::vector<std::filesystem::path>& package_path);

/// What learning does with an episode recorded in another world than the given one
/// (record::EpisodeInfo::world_hash differs from LearnOptions::world_hash).
enum class OtherWorlds {
  kOwn,       ///< judge it in the world it was recorded in (its world file, if unchanged); else leave it out
  kGiven,     ///< judge it in the given world all the same (a world edited since, on purpose)
  kLeaveOut,  ///< leave it out
};

struct LearnOptions {
  /// The given world (the CLI's --world, by default the project's kitchen): the surfaces and
  /// targets the frames are taken from for its episodes, and for episodes that do not say where
  /// they were recorded (schema 2 and before).
  sim::Task task;
  RigidTransform X_WS = RigidTransform::Identity();  ///< the person's stage in the world (hands-only)
  std::string world_name;  ///< the given world's name and content hash; an empty hash judges
  std::string world_hash;  ///< every episode in the given world
  OtherWorlds other_worlds = OtherWorlds::kOwn;
  std::vector<std::filesystem::path> package_path;  ///< to load the worlds episodes were recorded in
  RobotKinematics kinematics;
  bool hands_only = false;  ///< learn from the person's head and hands instead of the robot
  HandsOnly hands;
  double max_place_error = 0.10;  ///< m from the target beyond which a placement is left out
  /// Only the first N accepted pick-and-places per object (0: all), in episode order: for
  /// data-efficiency curves.
  int per_object = 0;
};

/// Which episodes: by id, by task label, or all complete ones (both empty).
struct Selection {
  std::vector<std::int64_t> ids;
  std::string task;
};

/// The edge frame E of `surface` at point p_W: on the surface's working edge where p_W is
/// along it, turned like the surface (x into it). Base poses are learned in it: the furniture,
/// not the object, bounds how close a base can stand.
RigidTransform EdgeFrame(const sim::Surface& surface, const Eigen::Vector3d& p_W);

/// Learns from the selected episodes of `store`, each judged in its world (LearnOptions::
/// other_worlds; the report says where, and which episodes were left out for their world).
/// Errors: the store cannot be read, no episode matches, an episode's robot is not the
/// kinematics' robot.
Result<SkillModel> Learn(record::EpisodeStore& store, const Selection& selection, const LearnOptions& options);

}  // namespace deimos::learn
