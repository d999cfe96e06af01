#pragma once
/// @file
/// Pick-and-places: an episode's grasps, lifts, carries and placements found in its events and
/// frames; the unit of the NEEM's actions, of the exports' summaries and of learning.

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/record/store.h"

namespace deimos::record {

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
