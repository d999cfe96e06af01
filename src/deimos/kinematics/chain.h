#pragma once
/// @file
/// KinematicChain: the serial chain of joints between two links of a RobotModel, prepared for
/// fast forward kinematics and Jacobians (fixed joints collapsed, principal axes detected).
/// Immutable and shareable between threads.
///
/// Chain configuration q: one entry per chain DOF, in root-to-tip order. A chain DOF is a model
/// DOF that moves some joint of the chain; a mimic joint in the chain follows its leader (its
/// Jacobian column adds to the leader's, times the multiplier).

#include <Eigen/Core>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/common/transform.h"
#include "deimos/model/robot_model.h"

namespace deimos::kinematics {

/// Longest chain supported (so that per-solve matrices live on the stack).
inline constexpr int kMaxChainDofs = 32;
/// Most moving joints (DOF-carrying and mimic) on a chain.
inline constexpr int kMaxChainSegments = 2 * kMaxChainDofs;

/// The 6 x n geometric Jacobian of a chain, rows (v; w) in the root frame, at most kMaxChainDofs
/// columns, never on the heap.
using ChainJacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxChainDofs>;

struct ChainDof {
  std::string name;   ///< the model joint that carries it
  int model_dof = -1; ///< index in the model's configuration vector
  model::JointType type = model::JointType::kRevolute;
  bool bounded = false;     ///< false for continuous joints
  double lower = 0, upper = 0;
};

class KinematicChain {
 public:
  /// The chain from link `root` down to link `tip`.
  /// Errors: unknown link names; `tip` not below `root`; a planar or floating joint on the way;
  /// no DOF on the way; more than kMaxChainDofs DOFs.
  static Result<std::shared_ptr<const KinematicChain>> Create(std::shared_ptr<const model::RobotModel> model,
                                                              std::string_view root, std::string_view tip);

  const model::RobotModel& model() const { return *model_; }
  int num_dofs() const { return static_cast<int>(dofs_.size()); }
  std::span<const ChainDof> dofs() const { return dofs_; }
  int root_link() const { return root_; }
  int tip_link() const { return tip_; }
  /// "root -> tip" for messages.
  std::string Describe() const;

  /// The joints on the way from root to tip (fixed ones included), as model joint indices.
  std::span<const int> model_joints() const { return model_joints_; }

  /// Pose of the tip in the root frame for chain configuration `q` (size num_dofs()); with
  /// `J` non-null also the geometric Jacobian; with `origins` non-empty (at least
  /// segments().size() points) also each moving joint's origin in the root frame. Never allocates.
  void ForwardKinematics(std::span<const double> q, RigidTransform& X_RT, ChainJacobian* J = nullptr,
                         std::span<Eigen::Vector3d> origins = {}) const;

  /// Every bounded DOF at the middle of its limits, continuous DOFs at 0 (allocates).
  std::vector<double> MidLimits() const;

  /// The chain configuration read from / written into a model configuration.
  void FromModel(std::span<const double> q_model, std::span<double> q_chain) const;
  void ToModel(std::span<const double> q_chain, std::span<double> q_model) const;

  struct Segment;
  /// The moving joints, root to tip, with the fixed joints before each folded in.
  std::span<const Segment> segments() const { return segments_; }
  /// The tip frame in the frame of the last moving joint (the fixed joints after it).
  const RigidTransform& X_last_T() const { return X_last_T_; }

  /// One moving joint of the chain after collapsing the fixed ones before it.
  struct Segment {
    RigidTransform X_prev_J;   ///< joint frame in the previous segment's moved frame (or root)
    Eigen::Vector3d axis;      ///< unit, in the joint frame
    bool prismatic = false;
    bool identity_rotation = false;  ///< X_prev_J has an exactly identity rotation
    int axis_index = -1;             ///< 0/1/2 when the axis is exactly +-x/y/z
    double axis_sign = 1;
    int dof = -1;                    ///< chain DOF that moves it
    double multiplier = 1, offset = 0;  ///< position = multiplier * q[dof] + offset
  };

 private:
  KinematicChain() = default;
  std::shared_ptr<const model::RobotModel> model_;
  int root_ = -1, tip_ = -1;
  std::vector<ChainDof> dofs_;
  std::vector<Segment> segments_;
  std::vector<int> model_joints_;
  RigidTransform X_last_T_ = RigidTransform::Identity();
};

}  // namespace deimos::kinematics
