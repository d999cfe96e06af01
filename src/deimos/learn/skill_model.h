#pragma once
/// @file
/// A skill model: for each object class, how the robot fetched and delivered it in the
/// episodes it was learned from, relative to the object and the surfaces, so that it transfers
/// to a moved object and a rearranged kitchen (docs/learning.md). The candidates themselves
/// (every accepted pick-and-place) plus a Gaussian fitted to the base poses, which orders and
/// extends the candidates. Written as JSON (`deimos learn -o skills.json`).
///
/// Frames: base poses are in the edge frame E (learner.h EdgeFrame) — on the surface's working
/// edge abreast of the object (at the grasp) or of where it came to rest (at the release),
/// turned like the surface, x into it — because the furniture bounds where a base can stand.
/// The tool is in the object's grasp frame O' — at the object's origin, turned like the surface
/// it stands on — so an upright object's own yaw (a cup's, a bowl's) does not matter; a lying
/// object (a spoon) uses its own yaw.

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"

namespace deimos::learn {

/// A planar pose (x, y, yaw) in some frame.
using Planar = std::array<double, 3>;

/// A Gaussian over planar poses: mean and covariance (yaw wrapped around the mean).
struct PlanarGaussian {
  Planar mean{0, 0, 0};
  std::array<std::array<double, 3>, 3> covariance{};  ///< row-major
  int samples = 0;
  /// Mahalanobis distance squared of `p` (a tiny ridge keeps it defined for one sample).
  double Distance2(const Planar& p) const;
};

/// One fetch, as a person did it inside the robot (or as converted from free hands).
struct GraspCandidate {
  Planar base{0, 0, 0};  ///< the base in E at the grasp
  double torso = 0;      ///< the torso DOF, m (0 for a robot without one)
  std::string arm;       ///< "right", "left"
  RigidTransform X_OC = RigidTransform::Identity();  ///< the tool centre in O' at the grasp
  Eigen::Vector3d approach = Eigen::Vector3d(0, 0, -1);  ///< unit direction the tool moved in on, O'
  double lift = 0.1;     ///< m the object was raised before carrying
  /// m: the height of the surface it was grasped from in the episode's world (NaN: not known, a
  /// skill file from before), so that the torso follows the trial's surfaces (act/executor.h).
  double surface = std::numeric_limits<double>::quiet_NaN();
  std::int64_t episode = 0;
};

/// One delivery.
struct PlaceCandidate {
  Planar base{0, 0, 0};  ///< the base in E at the release
  double torso = 0;
  std::string arm;
  double error = 0;  ///< m from the task's target, as the person put it
  double surface = std::numeric_limits<double>::quiet_NaN();  ///< m: the target surface's height there
  std::int64_t episode = 0;
};

struct ObjectSkill {
  std::string object;  ///< object class (the object's name in the world)
  bool lying = false;  ///< grasped in its own yaw (not symmetric about z)
  std::vector<GraspCandidate> grasps;
  std::vector<PlaceCandidate> places;
  PlanarGaussian grasp_base, place_base;
};

/// What learning kept and left out, and why.
struct LearnReport {
  int episodes = 0;          ///< read
  int pick_and_places = 0;   ///< found
  int accepted = 0;
  std::map<std::string, int> rejected;  ///< reason → count ("dropped", "detached", "not placed", ...)
  /// Where the episodes were judged: world name → episodes (LearnOptions::other_worlds).
  std::map<std::string, int> worlds;
  /// Whole episodes left out, by reason ("recorded in iai_kitchen, whose file has changed since",
  /// kNothingGrasped).
  std::map<std::string, int> episodes_left_out;
};

/// The reason of LearnReport::episodes_left_out for an episode in which nothing was grasped.
inline constexpr const char* kNothingGrasped = "nothing grasped (no pick-and-place)";

struct SkillModel {
  std::string robot;           ///< the robot it was learned for
  std::string source;          ///< "embodied", "hands-only", "heuristic"
  std::vector<ObjectSkill> objects;
  LearnReport report;
  const ObjectSkill* Find(const std::string& object) const;
};

/// The JSON form (docs/learning.md) and back. Errors name the file and the field.
std::string ToJson(const SkillModel& model);
Result<SkillModel> ParseSkills(const std::string& json, const std::filesystem::path& source);
Result<SkillModel> LoadSkills(const std::filesystem::path& path);

/// Fits mean and covariance to planar poses (yaw by its circular mean).
PlanarGaussian Fit(const std::vector<Planar>& poses);

}  // namespace deimos::learn
