#pragma once
/// @file
/// RobotModel: the immutable description of a robot (or of a world's articulated furniture):
/// links with frames, inertials, visuals and collisions; joints with type, axis, origin, limits,
/// mimic and dynamics; the kinematic tree and its degrees of freedom.
///
/// Built and validated by RobotModelBuilder (or the URDF loader, which uses it), then shared as
/// `std::shared_ptr<const RobotModel>`. Per-frame state lives elsewhere (kinematics::KinematicsData).
///
/// Configuration vector q: one entry per degree of freedom, in `dofs()` order (depth-first over
/// the tree, children in declaration order). Revolute, continuous and prismatic joints have one
/// DOF; planar joints three (x, y in the plane normal to the axis, then rotation about it);
/// floating joints six (x, y, z, then roll, pitch, yaw in the URDF convention). Fixed and mimic
/// joints have none: a mimic joint's position is multiplier * q[leader] + offset.

#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "deimos/common/diagnostics.h"
#include "deimos/common/result.h"
#include "deimos/common/transform.h"

namespace deimos::model {

enum class JointType { kFixed, kRevolute, kContinuous, kPrismatic, kPlanar, kFloating };

/// "fixed", "revolute", "continuous", "prismatic", "planar" or "floating" (the URDF spelling).
std::string_view ToString(JointType type);
/// Number of configuration entries a joint of this type contributes (0 for fixed).
int NumPositions(JointType type);

enum class GeometryType { kBox, kCylinder, kSphere, kMesh };
std::string_view ToString(GeometryType type);

/// A visual or collision shape in its own frame G. Boxes are centred; cylinders are centred and
/// along z (URDF convention); meshes are in the mesh file's frame, scaled by `mesh_scale`.
struct Geometry {
  GeometryType type = GeometryType::kBox;
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();  ///< full edge lengths, m
  double radius = 0;                                   ///< sphere/cylinder, m
  double length = 0;                                   ///< cylinder, m
  std::string mesh_uri;                                ///< as written in the URDF
  std::filesystem::path mesh_path;                     ///< resolved file; empty when missing
  Eigen::Vector3d mesh_scale = Eigen::Vector3d::Ones();
  bool missing = false;  ///< the mesh file could not be found (the link keeps its frame)
};

/// Surface colour and optional texture.
struct Material {
  std::string name;
  Eigen::Vector4d rgba = Eigen::Vector4d(0.8, 0.8, 0.8, 1.0);
  bool has_color = false;
  std::string texture_uri;
  std::filesystem::path texture_path;  ///< resolved; empty when none or missing
  bool texture_missing = false;
};

struct Visual {
  std::string name;
  RigidTransform X_LG = RigidTransform::Identity();  ///< geometry frame in the link frame
  Geometry geometry;
  std::optional<Material> material;
};

struct Collision {
  std::string name;
  RigidTransform X_LG = RigidTransform::Identity();
  Geometry geometry;
};

/// Mass properties; `I_CC` is the rotational inertia about the centre of mass in frame C.
struct Inertial {
  RigidTransform X_LC = RigidTransform::Identity();
  double mass = 0;        ///< kg
  Eigen::Matrix3d I_CC = Eigen::Matrix3d::Zero();  ///< kg m^2
};

struct Link {
  std::string name;
  int parent_joint = -1;  ///< -1 for the root
  int parent_link = -1;   ///< -1 for the root
  std::vector<int> child_joints;
  std::optional<Inertial> inertial;
  std::vector<Visual> visuals;
  std::vector<Collision> collisions;
  int source_line = 0;  ///< line in the source file, 0 if unknown
};

struct JointLimits {
  bool has_position_limits = false;  ///< false for continuous (unbounded) and fixed joints
  double lower = 0, upper = 0;       ///< rad or m
  double effort = 0;                 ///< N m or N
  double velocity = 0;               ///< rad/s or m/s
};

/// A mimic joint follows its leader: position = multiplier * leader + offset. The leader is
/// always a one-DOF joint (chains of mimics are resolved into one multiplier and offset).
struct Mimic {
  int leader = -1;  ///< joint index of the leading (DOF-carrying) joint
  double multiplier = 1;
  double offset = 0;
};

struct JointDynamics {
  double damping = 0;
  double friction = 0;
  /// The URDF has a <dynamics> element for the joint (even one of zeros). Where it has none,
  /// the simulation holds a furniture joint against gravity by defaults of its own (sim/mjcf.h).
  bool given = false;
};

struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;
  int child_link = -1;
  RigidTransform X_PJ = RigidTransform::Identity();  ///< joint frame in the parent link frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();   ///< unit, in the joint frame
  JointLimits limits;
  std::optional<Mimic> mimic;
  JointDynamics dynamics;
  int q_start = -1;  ///< first index in q, -1 when the joint has no DOF (fixed or mimic)
  int nq = 0;        ///< number of entries in q
  int source_line = 0;
};

/// One entry of the configuration vector.
struct Dof {
  std::string name;  ///< the joint's name, or "joint/x" etc. for multi-DOF joints
  int joint = -1;
  JointType type = JointType::kRevolute;
  bool bounded = false;  ///< has hard position limits
  double lower = 0, upper = 0;
};

class RobotModelBuilder;

/// An immutable, validated robot description. Link 0 is the root; links and joints are in
/// depth-first order, so every link's parent precedes it and joint i's child is a later link.
class RobotModel {
 public:
  const std::string& name() const { return name_; }
  /// The file the model was read from (empty for models built in code).
  const std::filesystem::path& source() const { return source_; }

  std::span<const Link> links() const { return links_; }
  std::span<const Joint> joints() const { return joints_; }
  std::span<const Dof> dofs() const { return dofs_; }
  const Link& link(int i) const { return links_.at(i); }
  const Joint& joint(int i) const { return joints_.at(i); }
  int num_links() const { return static_cast<int>(links_.size()); }
  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_dofs() const { return static_cast<int>(dofs_.size()); }
  int root_link() const { return 0; }

  /// Index of the link/joint called `name`, or nullopt.
  std::optional<int> FindLink(std::string_view name) const;
  std::optional<int> FindJoint(std::string_view name) const;
  /// Index in q of the one-DOF joint called `name`, or nullopt (fixed, mimic, unknown).
  std::optional<int> FindDof(std::string_view name) const;

  /// Indices of the joints on the path from `ancestor` down to `descendant` (in that order), or
  /// nullopt if `descendant` is not in the subtree of `ancestor`.
  std::optional<std::vector<int>> JointPath(int ancestor, int descendant) const;

  /// A configuration with every DOF at zero, clamped into its limits.
  std::vector<double> ZeroConfiguration() const;

 private:
  friend class RobotModelBuilder;
  RobotModel() = default;

  std::string name_;
  std::filesystem::path source_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<Dof> dofs_;
  std::unordered_map<std::string, int> link_index_;
  std::unordered_map<std::string, int> joint_index_;
};

/// A link as declared to the builder: like Link, without tree indices.
struct LinkSpec {
  std::string name;
  std::optional<Inertial> inertial;
  std::vector<Visual> visuals;
  std::vector<Collision> collisions;
  int source_line = 0;
};

/// A joint as declared to the builder: links and mimic leader by name.
struct JointSpec {
  std::string name;
  JointType type = JointType::kFixed;
  std::string parent;
  std::string child;
  RigidTransform X_PJ = RigidTransform::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  JointLimits limits;
  JointDynamics dynamics;
  std::string mimic_joint;  ///< empty: not a mimic joint
  double mimic_multiplier = 1;
  double mimic_offset = 0;
  int source_line = 0;
};

/// Collects links and joints, then validates and builds a RobotModel. Every check names the
/// source file and line: unknown parent/child links, duplicate names, two roots, a link with two
/// parents, loops, zero/NaN axes, non-finite numbers, inverted limits, negative mass (errors);
/// non-positive-definite inertia (warning); unknown mimic leaders and mimic cycles (errors).
class RobotModelBuilder {
 public:
  /// @param source  the file name used in messages (may be empty).
  RobotModelBuilder(std::string name, std::filesystem::path source);

  void AddLink(LinkSpec link) { links_.push_back(std::move(link)); }
  void AddJoint(JointSpec joint) { joints_.push_back(std::move(joint)); }
  std::vector<LinkSpec>& links() { return links_; }

  /// Validates and builds. Errors and warnings go to `diagnostics`; the returned Error carries
  /// the first error's message (all of them are in `diagnostics`).
  Result<std::shared_ptr<const RobotModel>> Build(Diagnostics& diagnostics) &&;

 private:
  // Build()'s stages (robot_model.cc).
  void CheckLinks(const std::string& file, Diagnostics& local);
  void CheckJoints(const std::string& file, Diagnostics& local);
  std::shared_ptr<RobotModel> Assemble();
  static void AssignDofs(RobotModel& model);
  std::string name_;
  std::filesystem::path source_;
  std::vector<LinkSpec> links_;
  std::vector<JointSpec> joints_;
};

/// Structural checks shared by the builder and by the URDF loader's pre-pass (which must run
/// them before urdfdom, because urdfdom rejects some of these with vaguer messages and accepts
/// others silently). Reports to `diagnostics`; returns false on any error.
struct TopologyLink {
  std::string name;
  int line = 0;
};
struct TopologyJoint {
  std::string name, parent, child, mimic;
  int line = 0;
};
bool CheckTopology(std::span<const TopologyLink> links, std::span<const TopologyJoint> joints,
                   const std::string& file, Diagnostics& diagnostics);

}  // namespace deimos::model
