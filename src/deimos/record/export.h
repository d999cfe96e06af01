#pragma once
/// @file
/// Episodes in the forms robot-learning people use (docs/recording.md): a KnowRob NEEM folder
/// (mongodump BSON: tf, SOMA/DUL triples, annotations, meta.json) and HDF5 in the robomimic
/// layout. The record module knows no kinematics: the caller passes the link and tool poses.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/record/store.h"

namespace deimos::record {

struct ExportOptions {
  /// Told the frames done so far and the episode's total (for a progress bar).
  std::function<void(std::int64_t done, std::int64_t total)> progress;
  /// The world pose of every robot link for a frame, in EpisodeInfo::links order; with
  /// `link_parents` (each link's parent index, -1 for the root). Empty: no robot links.
  std::function<std::vector<Pose7>(const Frame&)> link_poses;
  std::vector<int> link_parents;
  /// Each arm's tool centre in the world for a frame (EpisodeInfo::arms order). Empty: none.
  std::function<std::vector<Pose7>(const Frame&)> tool_poses;
  /// NEEM tf: a transform is logged again only when it moved this much since it was last
  /// logged (KnowRob's tf logger defaults: 1 mm, 0.001 rad); 0 logs every frame.
  double tf_distance = 0.001, tf_angle = 0.001;
  std::string world_frame = "map";
  std::string software = "deimos";
};

/// What a NEEM export wrote.
struct NeemSummary {
  std::int64_t tf_documents = 0, triples = 0, annotations = 0, actions = 0;
};

/// Writes `dir`/{meta.json, tf/roslog/tf.bson, triples/roslog/triples.bson,
/// annotations/roslog/annotations.bson} (each .bson with its mongodump .metadata.json), ready
/// for `mongorestore`. Errors: the episode does not exist, a file cannot be written.
Result<NeemSummary> ExportNeem(EpisodeStore& store, std::int64_t episode, const std::filesystem::path& dir,
                               const ExportOptions& options);

/// Writes the episodes as data/demo_0, demo_1, ... of one HDF5 file in the robomimic layout:
/// actions, states, rewards, dones and obs/ per demo; data's attributes total and env_args.
Status ExportHdf5(EpisodeStore& store, const std::vector<std::int64_t>& episodes, const std::filesystem::path& file,
                  const ExportOptions& options);

/// One pick-and-place as the events tell it, the unit of the NEEM's actions and of learning:
/// the gripper closing on the object, lifting it off a surface, carrying, setting it down on
/// another, and opening. Times on the episode's clock (s); -1 where the episode has no such
/// moment (an object taken from the air has no lift-off).
struct PickAndPlace {
  std::string object, gripper, from, to;  ///< from/to: the supporting surfaces ("" if none)
  double grasp_start = -1;   ///< the gripper starts closing
  double grasp = -1;         ///< grasp_begin
  double lift_off = -1;      ///< 1 cm above where it was grasped (-1: it never left a surface)
  double place_start = -1;   ///< the object starts its last descent before it is set down
  double set_down = -1;      ///< support_begin of the object (before, or just after, the release)
  double release = -1;       ///< grasp_end
  double release_end = -1;   ///< the gripper has opened
  // Where things were, for learning where to stand, how to hold and where to put (world poses):
  Pose7 base_at_grasp{}, base_at_release{};  ///< the robot's base at the grasp and at the release
  Pose7 object_at_grasp{};                   ///< the object when grasped
  Pose7 object_placed{};                     ///< where it came to rest: once set down and let go
  Pose7 object_in_palm{};                    ///< how it was held: its pose in the gripper's palm
  bool held_pose_known = false;              ///< object_in_palm was in the grasp event
};
/// What FindPickAndPlaces reads of a frame (time, base, objects, arms): long episodes stay small.
Frame PickAndPlaceView(const Frame& f);
/// Finds them in an episode's events and frames (the gripper closure says when it closes).
std::vector<PickAndPlace> FindPickAndPlaces(const EpisodeInfo& info, const std::vector<EventRecord>& events,
                                            const std::vector<Frame>& frames);
/// The same, reading the episode's frames from the store (as PickAndPlaceView) for a caller
/// that has no frames of its own.
Result<std::vector<PickAndPlace>> ReadPickAndPlaces(EpisodeStore& store, const EpisodeInfo& info,
                                                    const std::vector<EventRecord>& events);

/// `p` in the frame of `frame` (both world poses): frame⁻¹ · p. E.g. the object in the base's frame.
Pose7 RelativePose(const Pose7& frame, const Pose7& p);

/// One pick-and-place as a JSON object (`"type": "pick_and_place"`, its fields, and the object
/// in the base's frame at the grasp and at the release), as the JSON-lines and HDF5 exports
/// write it (docs/recording.md).
nlohmann::json PickAndPlaceJson(const PickAndPlace& p);

}  // namespace deimos::record
