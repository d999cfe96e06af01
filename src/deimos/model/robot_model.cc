#include "deimos/model/robot_model.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

namespace deimos::model {

std::string_view ToString(JointType type) {
  switch (type) {
    case JointType::kFixed: return "fixed";
    case JointType::kRevolute: return "revolute";
    case JointType::kContinuous: return "continuous";
    case JointType::kPrismatic: return "prismatic";
    case JointType::kPlanar: return "planar";
    case JointType::kFloating: return "floating";
  }
  return "unknown";
}

int NumPositions(JointType type) {
  switch (type) {
    case JointType::kFixed: return 0;
    case JointType::kPlanar: return 3;
    case JointType::kFloating: return 6;
    default: return 1;
  }
}

std::string_view ToString(GeometryType type) {
  switch (type) {
    case GeometryType::kBox: return "box";
    case GeometryType::kCylinder: return "cylinder";
    case GeometryType::kSphere: return "sphere";
    case GeometryType::kMesh: return "mesh";
  }
  return "unknown";
}

std::optional<int> RobotModel::FindLink(std::string_view name) const {
  auto it = link_index_.find(std::string(name));
  if (it == link_index_.end()) return std::nullopt;
  return it->second;
}

std::optional<int> RobotModel::FindJoint(std::string_view name) const {
  auto it = joint_index_.find(std::string(name));
  if (it == joint_index_.end()) return std::nullopt;
  return it->second;
}

std::optional<int> RobotModel::FindDof(std::string_view name) const {
  auto j = FindJoint(name);
  if (!j || joints_[*j].nq != 1) return std::nullopt;
  return joints_[*j].q_start;
}

std::optional<std::vector<int>> RobotModel::JointPath(int ancestor, int descendant) const {
  std::vector<int> path;
  int link = descendant;
  while (link != ancestor) {
    if (link < 0 || link >= num_links()) return std::nullopt;
    const int joint = links_[link].parent_joint;
    if (joint < 0) return std::nullopt;
    path.push_back(joint);
    link = links_[link].parent_link;
  }
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<double> RobotModel::ZeroConfiguration() const {
  std::vector<double> q(dofs_.size(), 0.0);
  for (size_t i = 0; i < dofs_.size(); ++i) {
    if (dofs_[i].bounded) q[i] = std::clamp(0.0, dofs_[i].lower, dofs_[i].upper);
  }
  return q;
}

namespace {

std::string Quote(const std::string& s) { return "'" + s + "'"; }

std::string LineRef(int line) { return line > 0 ? " (line " + std::to_string(line) + ")" : ""; }

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }
bool Finite(const RigidTransform& X) { return X.matrix().allFinite(); }

}  // namespace

bool CheckTopology(std::span<const TopologyLink> links, std::span<const TopologyJoint> joints,
                   const std::string& file, Diagnostics& diagnostics) {
  bool ok = true;
  auto error = [&](int line, const std::string& text) {
    diagnostics.Error(file, line, text);
    ok = false;
  };
  if (links.empty()) {
    error(0, "the robot has no links");
    return false;
  }
  std::unordered_map<std::string, int> link_at;  // name -> index into links
  for (size_t i = 0; i < links.size(); ++i) {
    auto [it, fresh] = link_at.emplace(links[i].name, static_cast<int>(i));
    if (!fresh) {
      error(links[i].line, "link " + Quote(links[i].name) + " is declared twice (first" +
                               LineRef(links[it->second].line) + ")");
    }
  }
  std::unordered_map<std::string, int> joint_at;
  for (size_t i = 0; i < joints.size(); ++i) {
    auto [it, fresh] = joint_at.emplace(joints[i].name, static_cast<int>(i));
    if (!fresh) {
      error(joints[i].line, "joint " + Quote(joints[i].name) + " is declared twice (first" +
                                LineRef(joints[it->second].line) + ")");
    }
  }
  std::vector<int> parent_joint(links.size(), -1);
  for (size_t j = 0; j < joints.size(); ++j) {
    const TopologyJoint& joint = joints[j];
    auto parent = link_at.find(joint.parent);
    auto child = link_at.find(joint.child);
    if (joint.parent.empty()) {
      error(joint.line, "joint " + Quote(joint.name) + " has no parent link");
    } else if (parent == link_at.end()) {
      error(joint.line, "joint " + Quote(joint.name) + " references unknown parent link " +
                            Quote(joint.parent));
    }
    if (joint.child.empty()) {
      error(joint.line, "joint " + Quote(joint.name) + " has no child link");
    } else if (child == link_at.end()) {
      error(joint.line, "joint " + Quote(joint.name) + " references unknown child link " +
                            Quote(joint.child));
    }
    if (parent == link_at.end() || child == link_at.end()) continue;
    if (joint.parent == joint.child) {
      error(joint.line, "joint " + Quote(joint.name) + " connects link " + Quote(joint.parent) +
                            " to itself (a loop)");
      continue;
    }
    int& pj = parent_joint[child->second];
    if (pj >= 0) {
      error(joint.line, "link " + Quote(joint.child) + " has two parent joints: " +
                            Quote(joints[pj].name) + LineRef(joints[pj].line) + " and " +
                            Quote(joint.name) + LineRef(joint.line) +
                            " (a URDF is a tree; closed chains are not supported)");
      continue;
    }
    pj = static_cast<int>(j);
  }
  if (!ok) return false;

  std::vector<int> roots;
  for (size_t i = 0; i < links.size(); ++i) {
    if (parent_joint[i] < 0) roots.push_back(static_cast<int>(i));
  }
  if (roots.size() > 1) {
    std::string names;
    for (size_t r = 0; r < roots.size(); ++r) {
      if (r == 4) {
        names += ", ... (" + std::to_string(roots.size()) + " in all)";
        break;
      }
      names += (r ? ", " : "") + Quote(links[roots[r]].name) + LineRef(links[roots[r]].line);
    }
    error(0, std::to_string(roots.size()) + " root links (links without a parent joint): " + names +
                 "; a URDF has exactly one root");
    return false;
  }
  // Each link has at most one parent, so following parents from any link either reaches the
  // root or runs into a loop. Walk from every link, colouring by walk; meeting the current
  // walk's colour again closes a loop, which is then reported once.
  std::vector<int> walk_of(links.size(), -1);
  for (size_t start = 0; start < links.size(); ++start) {
    int link = static_cast<int>(start);
    while (link >= 0 && walk_of[link] < 0) {
      walk_of[link] = static_cast<int>(start);
      link = parent_joint[link] >= 0 ? link_at.at(joints[parent_joint[link]].parent) : -1;
    }
    if (link < 0 || walk_of[link] != static_cast<int>(start)) continue;
    std::vector<int> loop{link};  // child -> parent order
    for (int l = link_at.at(joints[parent_joint[link]].parent); l != link;
         l = link_at.at(joints[parent_joint[l]].parent)) {
      loop.push_back(l);
    }
    std::reverse(loop.begin(), loop.end());  // parent -> child order
    std::string text = "the joints form a loop: ";
    for (int l : loop) text += Quote(links[l].name) + " -> ";
    const TopologyJoint& closing = joints[parent_joint[loop.front()]];
    error(closing.line, text + Quote(links[loop.front()].name) + " (closed by joint " +
                            Quote(closing.name) + ")");
  }
  if (roots.empty() && ok) error(0, "no root link: every link has a parent joint");

  // Mimic references and cycles.
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].mimic.empty()) continue;
    if (!joint_at.count(joints[j].mimic)) {
      error(joints[j].line, "joint " + Quote(joints[j].name) + " mimics unknown joint " +
                                Quote(joints[j].mimic));
      continue;
    }
    std::vector<int> chain{static_cast<int>(j)};
    int cur = static_cast<int>(j);
    while (!joints[cur].mimic.empty()) {
      auto next = joint_at.find(joints[cur].mimic);
      if (next == joint_at.end()) break;
      cur = next->second;
      auto again = std::find(chain.begin(), chain.end(), cur);
      if (again != chain.end()) {
        if (again == chain.begin()) {  // report each cycle once, from its smallest member
          const int smallest = *std::min_element(chain.begin(), chain.end());
          if (smallest == static_cast<int>(j)) {
            std::string text = "mimic cycle: ";
            for (int c : chain) text += Quote(joints[c].name) + " -> ";
            error(joints[j].line, text + Quote(joints[j].name));
          }
        }
        break;
      }
      chain.push_back(cur);
    }
  }
  return ok;
}

RobotModelBuilder::RobotModelBuilder(std::string name, std::filesystem::path source)
    : name_(std::move(name)), source_(std::move(source)) {}

// Per-link checks: finite values, mass and inertia (judged relative to the largest moment).
void RobotModelBuilder::CheckLinks(const std::string& file, Diagnostics& local) {
  auto error = [&](int line, const std::string& text) { local.Error(file, line, text); };
  auto warning = [&](int line, const std::string& text) { local.Warning(file, line, text); };
  for (LinkSpec& l : links_) {
    for (const Visual& v : l.visuals) {
      if (!Finite(v.X_LG)) error(l.source_line, "link " + Quote(l.name) + ": a visual origin is not finite");
    }
    for (const Collision& c : l.collisions) {
      if (!Finite(c.X_LG)) error(l.source_line, "link " + Quote(l.name) + ": a collision origin is not finite");
    }
    if (!l.inertial) continue;
    const Inertial& in = *l.inertial;
    if (!std::isfinite(in.mass) || !in.I_CC.allFinite() || !Finite(in.X_LC)) {
      error(l.source_line, "link " + Quote(l.name) + ": the inertial has a non-finite value");
      continue;
    }
    if (in.mass < 0) {
      std::ostringstream s;
      s << "link " << Quote(l.name) << " has negative mass " << in.mass;
      error(l.source_line, s.str());
      continue;
    }
    const Eigen::Vector3d eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(in.I_CC).eigenvalues();
    const double scale = std::max(1e-12, eig.cwiseAbs().maxCoeff());
    // Judged relative to the largest moment: principal moments of +-1e-22 beside 1e-6 are
    // rounding (a thin rod's), not a defect.
    const bool negative = eig.minCoeff() < -1e-9 * scale;
    const bool singular = in.mass > 0 && eig.maxCoeff() <= 0;
    // Principal moments must satisfy the triangle inequality (a physical rigid body).
    const bool triangle = eig(0) + eig(1) < eig(2) - 1e-6 * scale;
    if (negative || singular || triangle) {
      std::ostringstream s;
      s << "link " << Quote(l.name) << " has an inertia that is not physically valid (principal moments "
        << eig(0) << ", " << eig(1) << ", " << eig(2) << "; "
        << (negative || singular ? "not positive definite" : "triangle inequality violated") << ")";
      warning(l.source_line, s.str());
    }
  }

}

// Per-joint checks: finite values, limits, mimics.
void RobotModelBuilder::CheckJoints(const std::string& file, Diagnostics& local) {
  auto error = [&](int line, const std::string& text) { local.Error(file, line, text); };
  std::unordered_map<std::string, int> joint_at;
  for (size_t j = 0; j < joints_.size(); ++j) joint_at[joints_[j].name] = static_cast<int>(j);
  for (JointSpec& j : joints_) {
    const std::string jn = "joint " + Quote(j.name);
    if (!Finite(j.X_PJ)) error(j.source_line, jn + ": origin is not finite");
    if (j.type != JointType::kFixed && j.type != JointType::kFloating) {
      if (!Finite(j.axis)) {
        error(j.source_line, jn + " has a NaN or infinite axis");
      } else if (j.axis.norm() < 1e-9) {
        error(j.source_line, jn + " has a zero axis");
      } else {
        j.axis.normalize();
      }
    }
    if (j.type == JointType::kRevolute || j.type == JointType::kPrismatic) {
      j.limits.has_position_limits = true;
      if (!std::isfinite(j.limits.lower) || !std::isfinite(j.limits.upper)) {
        error(j.source_line, jn + " has non-finite limits");
      } else if (j.limits.lower > j.limits.upper) {
        std::ostringstream s;
        s << jn << " has inverted limits: lower " << j.limits.lower << " > upper " << j.limits.upper;
        error(j.source_line, s.str());
      }
    } else {
      j.limits.has_position_limits = false;
    }
    if (!std::isfinite(j.limits.effort) || !std::isfinite(j.limits.velocity) ||
        !std::isfinite(j.dynamics.damping) || !std::isfinite(j.dynamics.friction)) {
      error(j.source_line, jn + " has a non-finite effort, velocity, damping or friction");
    }
    if (!j.mimic_joint.empty()) {
      if (!std::isfinite(j.mimic_multiplier) || !std::isfinite(j.mimic_offset)) {
        error(j.source_line, jn + " has a non-finite mimic multiplier or offset");
      }
      if (NumPositions(j.type) != 1) {
        error(j.source_line, jn + " is a " + std::string(ToString(j.type)) +
                                 " joint and cannot mimic (only one-DOF joints can)");
      }
      const JointSpec& leader = joints_[joint_at.at(j.mimic_joint)];
      if (NumPositions(leader.type) != 1) {
        error(j.source_line, jn + " mimics " + Quote(leader.name) + ", a " +
                                 std::string(ToString(leader.type)) +
                                 " joint (a mimic leader must have one DOF)");
      }
    }
  }
}

// The model's links and joints in depth-first order from the root (children in declaration
// order), mimic chains resolved to their leader.
std::shared_ptr<RobotModel> RobotModelBuilder::Assemble() {
  // Depth-first order from the root; children in declaration order.
  std::unordered_map<std::string, int> spec_link;
  for (size_t i = 0; i < links_.size(); ++i) spec_link[links_[i].name] = static_cast<int>(i);
  std::vector<std::vector<int>> children(links_.size());  // spec link -> spec joints
  std::vector<bool> has_parent(links_.size(), false);
  for (size_t j = 0; j < joints_.size(); ++j) {
    children[spec_link.at(joints_[j].parent)].push_back(static_cast<int>(j));
    has_parent[spec_link.at(joints_[j].child)] = true;
  }
  const int root = static_cast<int>(std::find(has_parent.begin(), has_parent.end(), false) - has_parent.begin());

  auto model = std::shared_ptr<RobotModel>(new RobotModel());
  model->name_ = name_;
  model->source_ = source_;
  std::vector<int> joint_order;  // spec joint indices in model order
  std::vector<int> new_link(links_.size(), -1);
  std::function<void(int, int, int)> visit = [&](int spec_l, int parent_new, int via_joint) {
    const int index = static_cast<int>(model->links_.size());
    new_link[spec_l] = index;
    LinkSpec& s = links_[spec_l];
    Link link;
    link.name = s.name;
    link.parent_link = parent_new;
    link.parent_joint = via_joint;
    link.inertial = std::move(s.inertial);
    link.visuals = std::move(s.visuals);
    link.collisions = std::move(s.collisions);
    link.source_line = s.source_line;
    model->links_.push_back(std::move(link));
    for (int sj : children[spec_l]) {
      const int new_joint = static_cast<int>(joint_order.size());
      joint_order.push_back(sj);
      model->links_[index].child_joints.push_back(new_joint);
      visit(spec_link.at(joints_[sj].child), index, new_joint);
    }
  };
  visit(root, -1, -1);

  std::unordered_map<std::string, int> new_joint_of;
  for (size_t k = 0; k < joint_order.size(); ++k) new_joint_of[joints_[joint_order[k]].name] = static_cast<int>(k);
  for (size_t k = 0; k < joint_order.size(); ++k) {
    JointSpec& s = joints_[joint_order[k]];
    Joint j;
    j.name = s.name;
    j.type = s.type;
    j.parent_link = new_link[spec_link.at(s.parent)];
    j.child_link = new_link[spec_link.at(s.child)];
    j.X_PJ = s.X_PJ;
    j.axis = s.axis;
    j.limits = s.limits;
    j.dynamics = s.dynamics;
    j.source_line = s.source_line;
    model->joints_.push_back(std::move(j));
  }
  // Resolve mimic chains to their DOF-carrying leader by composing the affine maps:
  // this = mult * x + off, and x = m * y + o gives this = (mult * m) * y + (mult * o + off).
  for (size_t k = 0; k < joint_order.size(); ++k) {
    const JointSpec* s = &joints_[joint_order[k]];
    if (s->mimic_joint.empty()) continue;
    Mimic m;
    while (!s->mimic_joint.empty()) {
      m.offset += m.multiplier * s->mimic_offset;
      m.multiplier *= s->mimic_multiplier;
      m.leader = new_joint_of.at(s->mimic_joint);
      s = &joints_[joint_order[m.leader]];
    }
    model->joints_[k].mimic = m;
  }

  return model;
}

// The configuration vector: one entry per DOF of every moving, non-mimic joint; the name index.
void RobotModelBuilder::AssignDofs(RobotModel& m) {
  for (Joint& j : m.joints_) {
    if (j.type == JointType::kFixed || j.mimic) continue;
    j.q_start = static_cast<int>(m.dofs_.size());
    j.nq = NumPositions(j.type);
    const int ji = static_cast<int>(&j - m.joints_.data());
    if (j.nq == 1) {
      m.dofs_.push_back({j.name, ji, j.type, j.limits.has_position_limits, j.limits.lower, j.limits.upper});
    } else {
      static const char* kPlanar[] = {"x", "y", "yaw"};
      static const char* kFloating[] = {"x", "y", "z", "roll", "pitch", "yaw"};
      for (int c = 0; c < j.nq; ++c) {
        const char* suffix = j.type == JointType::kPlanar ? kPlanar[c] : kFloating[c];
        m.dofs_.push_back({j.name + "/" + suffix, ji, j.type, false, 0.0, 0.0});
      }
    }
  }
  for (size_t i = 0; i < m.links_.size(); ++i) m.link_index_[m.links_[i].name] = static_cast<int>(i);
  for (size_t i = 0; i < m.joints_.size(); ++i) m.joint_index_[m.joints_[i].name] = static_cast<int>(i);
}

Result<std::shared_ptr<const RobotModel>> RobotModelBuilder::Build(Diagnostics& diagnostics) && {
  const std::string file = source_.string();
  Diagnostics local;
  auto finish = [&]() -> Result<std::shared_ptr<const RobotModel>> {
    diagnostics.Merge(local);
    return InvalidInput(local.ErrorText());
  };

  std::vector<TopologyLink> tlinks;
  std::vector<TopologyJoint> tjoints;
  for (const LinkSpec& l : links_) tlinks.push_back({l.name, l.source_line});
  for (const JointSpec& j : joints_) {
    tjoints.push_back({j.name, j.parent, j.child, j.mimic_joint, j.source_line});
  }
  if (!CheckTopology(tlinks, tjoints, file, local)) return finish();

  CheckLinks(file, local);
  CheckJoints(file, local);
  if (local.has_errors()) return finish();
  std::shared_ptr<RobotModel> model = Assemble();
  AssignDofs(*model);
  diagnostics.Merge(local);
  return std::shared_ptr<const RobotModel>(std::move(model));
}

}  // namespace deimos::model
