#pragma once
/// @file
/// How frames and name lists are laid out in a store (docs/recording.md), shared by the back
/// ends so that a SQLite file and a PostgreSQL database hold the same bytes. Internal to record.

#include <functional>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/record/episode.h"

namespace deimos::record::codec {

constexpr int kSchemaVersion = 1;
constexpr size_t kArmWidth = 11;  ///< doubles per arm in the `arms` blob

/// 7 doubles per pose, back to back.
std::vector<double> PackPoses(const std::vector<Pose7>& poses);
std::vector<Pose7> UnpackPoses(const std::vector<double>& v);
/// 11 doubles per arm: attached 0/1, error, target pose 7, gripper, held object index or -1.
std::vector<double> PackArms(const std::vector<ArmFrame>& arms);
std::vector<ArmFrame> UnpackArms(const std::vector<double>& v);
/// A JSON array of strings, and back (anything else reads as empty).
std::string NamesJson(const std::vector<std::string>& names);
std::vector<std::string> ParseNames(const std::string& text);
/// An episode's metadata from a row of the episodes query both stores run (columns: id, robot,
/// profile, world, task, software, rate, started, ended, complete, calibration, dofs, links,
/// objects, furniture_dofs, arms, robot_urdf, frame count, event count, last frame's t).
EpisodeInfo UnpackInfo(const std::function<std::string(int)>& text, const std::function<double(int)>& number);

/// Fills a frame's arrays from its six blobs in schema order (input, base, q, objects,
/// furniture_q, arms), `blob(k)` giving the k-th; an error naming `where` and the tick if the
/// base is not 7 numbers.
Status UnpackFrame(const std::function<std::vector<double>(int)>& blob, Frame& f, const std::string& where);

}  // namespace deimos::record::codec
