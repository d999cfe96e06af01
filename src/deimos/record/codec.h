#pragma once
/// @file
/// How frames and name lists are laid out in a store (docs/recording.md), shared by the back
/// ends so that a SQLite file and a PostgreSQL database hold the same bytes. Internal to record.

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/record/episode.h"

namespace deimos::record::codec {

constexpr int kSchemaVersion = 3;  // 2: episodes.player, outcome, score; 3: episodes.world_file, world_hash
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
/// The first byte at which `text` is not valid UTF-8, or npos.
size_t InvalidUtf8At(std::string_view text);

/// An episode's metadata from a row of the episodes query both stores run (columns: id, robot,
/// profile, world, task, software, rate, started, ended, complete, calibration, dofs, links,
/// objects, furniture_dofs, arms, robot_urdf, frame count, event count, last frame's t). A row
/// is untrusted: text that is not UTF-8, a non-finite number or a name list that is not a JSON
/// array of strings is an error naming `where`, the episode and the column.
Result<EpisodeInfo> UnpackInfo(const std::function<std::string(int)>& text, const std::function<double(int)>& number,
                               const std::string& where);

/// A stored array of doubles as the store hands it over.
struct BlobView {
  const void* data = nullptr;
  size_t bytes = 0;
};

/// Fills a frame's arrays from its six blobs in schema order (input, base, q, objects,
/// furniture_q, arms), `blob(k)` giving the k-th. Errors name `where`, the tick and the column:
/// a blob whose length is not a whole number of doubles (truncated), a base that is not 7
/// numbers, poses or arms that are not whole, a NaN or an infinity.
Status UnpackFrame(const std::function<BlobView(int)>& blob, Frame& f, const std::string& where);

}  // namespace deimos::record::codec
