#pragma once
/// @file
/// A collision check for planning: would the robot at (X_WB, q), with what it holds, touch the
/// world (furniture, and objects other than the ones allowed)? It uses the simulation's own
/// geometry and MuJoCo's own narrow phase on a scratch copy of a world, so a plan that passes
/// it does not collide in the simulation (up to the margin). One per thread.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "deimos/common/transform.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/sim/simulation.h"

struct mjData_;

namespace deimos::sim {

/// What the robot would touch: a robot link (or the held object: robot_link -1) against a
/// furniture link or an object.
struct Collision {
  bool colliding = false;
  int robot_link = -1;      ///< -1: the held object
  int furniture_link = -1;  ///< or -1
  int object = -1;          ///< or -1
  double depth = 0;         ///< m, positive = penetrating (margin included)
};

/// The object a gripper holds, for the check: it moves with the palm.
struct HeldObject {
  int gripper = -1;  ///< -1: nothing held
  int object = -1;
  RigidTransform X_PO = RigidTransform::Identity();  ///< the object in the palm link
};

class CollisionChecker {
 public:
  /// Needs a model with a robot.
  explicit CollisionChecker(std::shared_ptr<const SimModel> model);
  ~CollisionChecker();
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;

  const SimModel& model() const { return *model_; }
  /// Takes the furniture's and the objects' poses from `world` (once per planning query).
  void Update(const WorldState& world);

  /// Checks the robot at (X_WB, q) (q: model configuration) and `held`. Objects in `ignore`
  /// (and the held one) are not obstacles; geometry lower than `floor_height` (the floor) is
  /// not either. Contacts closer than `margin` (m) count. Never allocates.
  Collision Check(const RigidTransform& X_WB, std::span<const double> q, const HeldObject& held = {},
                  std::span<const int> ignore = {}, double margin = 0.0);
  /// The same for only the robot's links with `links[link]` != 0 (robot link index; the held
  /// object is not checked): whether the base alone would touch something, say. Objects in
  /// `ignore` (the one a gripper holds: it goes with the robot) are not obstacles.
  Collision CheckLinks(const RigidTransform& X_WB, std::span<const double> q, std::span<const std::uint8_t> links,
                       double margin = 0.0, std::span<const int> ignore = {});
  /// Number of Check() calls so far.
  long checks() const { return checks_; }

 private:
  struct Obstacle {
    int geom;
    int furniture_link, object;
    Eigen::Vector3d lo, hi;
  };
  Collision Against(int g, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int robot_link, const HeldObject& held,
                    std::span<const int> ignore, double margin);
  void Place(int g, const RigidTransform& X_WG);

  std::shared_ptr<const SimModel> model_;
  mjData_* data_ = nullptr;
  std::unique_ptr<kinematics::KinematicsData> fk_;
  std::vector<Obstacle> obstacles_;
  std::vector<int> robot_geoms_;                 // every geom of the robot
  std::vector<std::vector<int>> object_geoms_;   // per object
  std::vector<RigidTransform> geom_local_;       // per geom: in its body
  std::vector<unsigned char> narrow_;
  double floor_height_ = 0.02;
  long checks_ = 0;
};

}  // namespace deimos::sim
