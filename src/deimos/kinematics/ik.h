#pragma once
/// @file
/// Inverse kinematics of a KinematicChain: find q with the tip at a goal pose, every returned
/// configuration within the joint limits.
///
/// Shape: an IkSolver is immutable and shared (it holds the chain); each thread or session owns
/// an IkData made by the solver, reused for every solve (no allocation per solve).

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/kinematics/chain.h"

namespace deimos::kinematics {

enum class IkStatus {
  kConverged,   ///< within both tolerances (and the limits)
  kBestEffort,  ///< goal not reached: the configuration within limits closest to it that was found
  kFailed,      ///< no usable configuration (the seed, clamped into the limits, is returned)
};

/// "converged", "best_effort" or "failed".
std::string_view ToString(IkStatus status);

struct IkOptions {
  /// Wall-clock budget per solve, s. Solvers with restarts use all of it when the goal is not
  /// reached; the reference `kdl` solver ignores it (one Newton-Raphson run, as configured then).
  double time_budget = 0.005;
  /// At most this many starts (0: limited by time only). Makes a solve independent of the
  /// machine's speed (tests use it).
  int max_attempts = 0;
  double position_tolerance = 1e-5;     ///< m, norm of the position error
  double orientation_tolerance = 1e-5;  ///< rad, angle of the rotation error
  /// Metres of position error that weigh as much as one radian of orientation error; 0 makes a
  /// position-only goal (the orientation is then ignored, also for convergence).
  double orientation_weight = 1.0;
  /// Empty, or one entry per chain DOF: a posture to drift towards in the null space (a natural
  /// elbow for a redundant arm) without moving the tip.
  std::vector<double> rest_posture;
  double rest_gain = 0.1;  ///< fraction of the way to the rest posture per iteration
  /// Largest change of any joint from the seed, rad or m (infinity: no limit).
  double max_joint_step = std::numeric_limits<double>::infinity();
  /// Track a moving goal from the previous solution (the seed): restarts stay near the seed, so
  /// the result never jumps to another IK branch when a nearby solution exists.
  bool teleoperation = false;
  /// Teleoperation: empty, or one entry per chain DOF, the most that joint may move from the seed
  /// in one solve (rad or m: its speed limit times the frame time). When the solution nearest the
  /// seed is further, the arm reconfigures: the result moves towards it along the straight line
  /// in joint space, every joint within its bound (kBestEffort, `IkResult::reconfiguring`), and
  /// the next solves of the stream carry on towards it. A stream then never jumps: what a
  /// redundant arm cannot track continuously it reaches at the robot's speed, off the goal
  /// meanwhile.
  std::vector<double> max_step_per_dof;
  std::uint64_t random_seed = 1;  ///< restarts are deterministic for a given seed
};

struct IkResult {
  IkStatus status = IkStatus::kFailed;
  double position_error = 0;     ///< m
  double orientation_error = 0;  ///< rad
  int iterations = 0;            ///< over all attempts
  int attempts = 0;              ///< starts (1 + restarts)
  bool reconfiguring = false;    ///< on the way to another configuration (max_step_per_dof)
  double time = 0;               ///< s
};

/// Per-thread state of a solver; the solution of the last solve is `q()`.
class IkData {
 public:
  virtual ~IkData() = default;
  /// The last solution (chain configuration, size chain.num_dofs()).
  std::span<const double> q() const { return q_; }

 protected:
  explicit IkData(int dofs) : q_(dofs, 0.0) {}
  friend class IkSolver;
  std::vector<double> q_;
};

/// The solver interface (non-virtual Solve validates, then calls the implementation).
class IkSolver {
 public:
  virtual ~IkSolver() = default;
  const KinematicChain& chain() const { return *chain_; }
  /// "deimos", "kdl" or "kdl-restarts".
  virtual std::string_view name() const = 0;
  /// Makes the per-thread data (allocates; once per thread).
  virtual std::unique_ptr<IkData> MakeData() const = 0;

  /// Solves for q with the tip pose X_RT(q) at `X_RT_goal` (tip in the chain root frame),
  /// starting at `q_seed`. The solution is in `data.q()`, always within the joint limits.
  /// @param q_seed  size chain().num_dofs(); radians/metres.
  /// @returns status, residuals, iterations, attempts and time. Never allocates.
  /// @throws std::invalid_argument if q_seed has the wrong size, the seed or goal is not finite,
  ///         or `data` was made by another solver.
  IkResult Solve(IkData& data, const RigidTransform& X_RT_goal, std::span<const double> q_seed,
                 const IkOptions& options = {}) const;

 protected:
  explicit IkSolver(std::shared_ptr<const KinematicChain> chain) : chain_(std::move(chain)) {}
  static std::vector<double>& Solution(IkData& data) { return data.q_; }

 private:
  virtual bool Owns(const IkData& data) const = 0;
  virtual IkResult DoSolve(IkData& data, const RigidTransform& X_RT_goal, std::span<const double> q_seed,
                           const IkOptions& options) const = 0;
  std::shared_ptr<const KinematicChain> chain_;
};

/// The solvers by name: "deimos" (the default), "kdl" (KDL's NR_JL as the 2020 reference
/// configured it: 100 iterations, eps 1e-6, pseudo-inverse velocity solver, continuous joints
/// clamped to [-pi, pi]) and "kdl-restarts" (the same with random restarts inside the budget).
/// Errors: unknown name; a kdl solver for a chain with mimic joints (KDL has none).
Result<std::unique_ptr<IkSolver>> MakeIkSolver(std::string_view name, std::shared_ptr<const KinematicChain> chain);

/// The names MakeIkSolver() accepts.
std::vector<std::string> IkSolverNames();

/// Position error (m) and orientation error (rad) of `X` against `X_goal`.
void PoseError(const RigidTransform& X_goal, const RigidTransform& X, double& position_error,
               double& orientation_error);

/// `a - b` for a DOF: wrapped into [-pi, pi] for continuous joints.
double DofDifference(const ChainDof& dof, double a, double b);

}  // namespace deimos::kinematics
