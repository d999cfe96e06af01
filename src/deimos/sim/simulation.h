#pragma once
/// @file
/// A MuJoCo 2.2.2 simulation of a WorldModel. MuJoCo's headers stay inside sim/.

#include <memory>
#include <string>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/sim/mjcf.h"
#include "deimos/sim/world.h"

struct mjModel_;
struct mjData_;

namespace deimos::sim {

class Simulation {
 public:
  /// Generates the MJCF and loads it; MuJoCo's compile errors come back as the Error.
  static Result<std::unique_ptr<Simulation>> Create(const WorldModel& world, const MjcfOptions& options = {});
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// Advances by `seconds` in physics steps. Never allocates.
  void Step(double seconds);
  /// Back to the spawn state.
  void Reset();
  double time() const;

  int num_objects() const { return static_cast<int>(object_body_.size()); }
  /// World pose of object `i` (in WorldModel::objects order).
  RigidTransform ObjectPose(int i) const;
  /// Linear speed of object `i`, m/s.
  double ObjectSpeed(int i) const;
  /// Position of a furniture joint (e.g. the drawer), or NaN if there is none of that name.
  double JointPosition(const std::string& joint) const;
  const std::string& mjcf() const { return mjcf_; }

 private:
  Simulation() = default;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  std::vector<int> object_body_;
  std::string furniture_prefix_;
  std::string mjcf_;
};

}  // namespace deimos::sim
