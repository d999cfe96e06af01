#include "deimos/embody/profile_guess.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <deque>
#include <nlohmann/json.hpp>
#include <optional>

#include "deimos/embody/profile.h"
#include "deimos/kinematics/forward_kinematics.h"

namespace deimos::embody {

namespace {

using nlohmann::ordered_json;
using model::Joint;
using model::JointType;
using model::RobotModel;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool Contains(const std::string& name, std::initializer_list<const char*> words) {
  const std::string n = Lower(name);
  return std::any_of(words.begin(), words.end(), [&](const char* w) { return n.find(w) != std::string::npos; });
}

bool Turns(const Joint& j) { return j.type == JointType::kRevolute || j.type == JointType::kContinuous; }
bool HasDof(const Joint& j) { return j.nq > 0; }
// A joint of a hand, not of an arm: its name says so.
bool HandJoint(const Joint& j) { return Contains(j.name, {"finger", "gripper", "hand", "jaw", "thumb", "knuckle", "palm"}); }

double Round(double v) { return std::round(v * 1e4) / 1e4; }

class Guesser {
 public:
  explicit Guesser(const RobotModel& robot) : robot_(robot), fk_(robot) {
    q0_ = robot.ZeroConfiguration();
    kinematics::ForwardKinematics(robot_, fk_, q0_, RigidTransform::Identity());
  }

  Result<ProposedProfile> Run();

 private:
  struct Chain {
    std::vector<int> joints;  // the arm's DOF joints, root to tip
    int root = -1, tip = -1;  // links
    std::string side;         // "left", "right" or ""
  };

  // The first moving joints below `link` on every branch (through fixed joints).
  std::vector<int> NextMoving(int link) const {
    std::vector<int> out;
    for (int j : robot_.link(link).child_joints) {
      const Joint& joint = robot_.joint(j);
      if (joint.type == JointType::kFixed) {
        const std::vector<int> below = NextMoving(joint.child_link);
        out.insert(out.end(), below.begin(), below.end());
      } else {
        out.push_back(j);
      }
    }
    return out;
  }
  std::vector<int> NextDofs(int link) const {
    std::vector<int> out = NextMoving(link);
    std::erase_if(out, [&](int j) { return !HasDof(robot_.joint(j)); });
    return out;
  }
  // The arm chain continues from `joint` to the next when that is the only joint with a DOF
  // below it and it turns, and is not a hand's.
  std::optional<int> Continues(int joint) const {
    const std::vector<int> next = NextDofs(robot_.joint(joint).child_link);
    if (next.size() != 1) return std::nullopt;
    const Joint& n = robot_.joint(next[0]);
    if (!Turns(n) || HandJoint(n)) return std::nullopt;
    return next[0];
  }
  // The nearest joint with a DOF above `link`, or -1.
  int DofAbove(int link) const {
    for (int l = link; l > 0; l = robot_.link(l).parent_link) {
      const Joint& j = robot_.joint(robot_.link(l).parent_joint);
      if (HasDof(j)) return robot_.link(l).parent_joint;
    }
    return -1;
  }
  Eigen::Vector3d AxisW(int joint) const {
    const Joint& j = robot_.joint(joint);
    return (fk_.X_WL(j.parent_link) * j.X_PJ).linear() * j.axis;
  }
  std::string Name(int link) const { return robot_.link(link).name; }
  // Links below `link` (itself included), breadth first.
  std::vector<int> Below(int link, bool fixed_only = false) const {
    std::vector<int> out;
    std::deque<int> todo{link};
    while (!todo.empty()) {
      const int l = todo.front();
      todo.pop_front();
      out.push_back(l);
      for (int j : robot_.link(l).child_joints) {
        if (!fixed_only || robot_.joint(j).type == JointType::kFixed) todo.push_back(robot_.joint(j).child_link);
      }
    }
    return out;
  }
  // The size of what moves with `link` (its subtree's visual and collision shapes; a mesh counts
  // as large): an actuator's internal joint moves nothing, or a millimetre placeholder.
  double Extent(int link) const {
    double size = 0;
    for (int l : Below(link)) {
      auto shape = [&](const model::Geometry& g) {
        switch (g.type) {
          case model::GeometryType::kBox: return g.box_size.maxCoeff();
          case model::GeometryType::kCylinder: return std::max(2 * g.radius, g.length);
          case model::GeometryType::kSphere: return 2 * g.radius;
          case model::GeometryType::kMesh: return 1.0;
        }
        return 0.0;
      };
      for (const model::Visual& v : robot_.link(l).visuals) size = std::max(size, shape(v.geometry));
      for (const model::Collision& c : robot_.link(l).collisions) size = std::max(size, shape(c.geometry));
    }
    return size;
  }
  void Found(std::string part, std::string choice, std::string confidence, std::string why) {
    findings_.push_back({std::move(part), std::move(choice), std::move(confidence), std::move(why)});
  }

  std::vector<Chain> Chains() const;
  ordered_json Arm(const Chain& chain, const std::string& name, int hand);

  const RobotModel& robot_;
  kinematics::KinematicsData fk_;
  std::vector<double> q0_;
  std::vector<ProfileFinding> findings_;
};

std::vector<Guesser::Chain> Guesser::Chains() const {
  std::vector<Chain> chains;
  for (int j = 0; j < static_cast<int>(robot_.joints().size()); ++j) {
    const Joint& joint = robot_.joint(j);
    if (!HasDof(joint) || !Turns(joint) || HandJoint(joint)) continue;
    // Only where a chain starts: not the continuation of the joint above it.
    const int above = DofAbove(joint.parent_link);
    if (above >= 0 && Continues(above) == j) continue;
    Chain c;
    c.joints.push_back(j);
    for (std::optional<int> next = Continues(j); next; next = Continues(*next)) c.joints.push_back(*next);
    c.root = joint.parent_link;
    c.tip = robot_.joint(c.joints.back()).child_link;
    chains.push_back(std::move(c));
  }
  return chains;
}

ordered_json Guesser::Arm(const Chain& c, const std::string& name, int hand) {
  ordered_json arm;
  const int wrist = c.tip;
  int tip = wrist;
  // A tool frame fixed right on the last link is the chain's end (TIAGo's arm_right_tool_link).
  for (int j : robot_.link(wrist).child_joints) {
    if (robot_.joint(j).type == JointType::kFixed && Contains(Name(robot_.joint(j).child_link), {"tool"})) {
      tip = robot_.joint(j).child_link;
      break;
    }
  }
  arm["name"] = name;
  arm["hand"] = hand == 0 ? "left" : "right";
  arm["root"] = Name(c.root);
  arm["tip"] = Name(tip);
  Found("arm " + name, Name(c.root) + " -> " + Name(tip) + " (" + std::to_string(c.joints.size()) + " joints)",
        c.joints.size() >= 6 ? "sure" : "likely",
        std::to_string(c.joints.size()) + " revolute joints in series from " + robot_.joint(c.joints.front()).name + " to " +
            robot_.joint(c.joints.back()).name + (c.side.empty() ? "" : "; named " + c.side));
  // The gripper: the joints with a DOF below the wrist that move a finger: not a finger's
  // spread (abduction), not an actuator's own joint that moves nothing of size (the PR2's motor
  // slider, the Hey5's motor joints with their 1 mm spheres) unless it moves a named frame (the
  // PR2's gap joint moves its l_finger_tip_frame: the opening the PR2 reports).
  std::vector<int> dofs;
  std::vector<int> finger_links;
  int internal = 0;
  for (int l : Below(wrist)) {
    if (l == wrist) continue;
    const Joint& j = robot_.joint(robot_.link(l).parent_joint);
    if (j.type == JointType::kFixed) continue;
    if (Extent(l) < 0.005 && !Contains(Name(l), {"_frame"})) {
      internal += HasDof(j);
      continue;
    }
    finger_links.push_back(l);
    if (HasDof(j) && j.limits.has_position_limits && !Contains(j.name, {"abd"})) dofs.push_back(robot_.link(l).parent_joint);
  }
  // The fingertips: the last links of each finger, which may be fixed to it (Baxter's
  // r_gripper_l_finger_tip, 11 cm out from where the finger slides).
  std::vector<int> tips;
  for (int f : finger_links) {
    for (int l : Below(f, true)) {
      if (robot_.link(l).child_joints.empty()) tips.push_back(l);
    }
  }
  // The tool centre: a named frame below the wrist, else between the fingertips.
  const RigidTransform X_WT = fk_.X_WL(tip);
  std::optional<RigidTransform> X_TC;
  std::string centre;
  for (const char* word : {"tcp", "grasping_frame", "grasp", "tool_frame", "end_effector", "tool0"}) {
    for (int l : Below(wrist, true)) {
      if (l != tip && Contains(Name(l), {word})) {
        X_TC = X_WT.inverse() * fk_.X_WL(l);
        centre = Name(l);
        break;
      }
    }
    if (X_TC) break;
  }
  if (!X_TC && !tips.empty()) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int l : tips) mean += fk_.X_WL(l).translation();
    X_TC = RigidTransform::Identity();
    X_TC->translation() = X_WT.inverse() * (mean / static_cast<double>(tips.size()));
    centre = "between the fingertips";
  }
  if (X_TC) {
    const Eigen::Matrix3d R = X_TC->linear();
    const Eigen::Vector3d t = X_TC->translation(), rpy = R.eulerAngles(2, 1, 0).reverse();  // roll, pitch, yaw
    arm["tool_offset"] = {{"xyz", {Round(t.x()), Round(t.y()), Round(t.z())}}, {"rpy", {Round(rpy.x()), Round(rpy.y()), Round(rpy.z())}}};
    Found("tool " + name, centre, centre == "between the fingertips" ? "guess" : "likely", "the tool centre the hand is held at, in " + Name(tip));
  } else {
    Found("tool " + name, Name(tip), "guess", "nothing below the wrist names a tool centre: the tip itself");
  }
  if (!dofs.empty()) {
    // Open is the limit where the fingers are farthest from the tool centre.
    auto spread = [&](bool upper) {
      std::vector<double> q = q0_;
      for (int j : dofs) {
        const Joint& joint = robot_.joint(j);
        q[static_cast<size_t>(joint.q_start)] = upper ? joint.limits.upper : joint.limits.lower;
      }
      kinematics::KinematicsData fk(robot_);
      kinematics::ForwardKinematics(robot_, fk, q, RigidTransform::Identity());
      const Eigen::Vector3d p_WC = (fk.X_WL(tip) * X_TC.value_or(RigidTransform::Identity())).translation();
      double sum = 0;
      for (int l : tips) sum += (fk.X_WL(l).translation() - p_WC).norm();
      return sum;
    };
    const double lower = spread(false), upper = spread(true);
    const bool open_upper = upper >= lower;
    std::string joints;
    for (int j : dofs) {
      arm["gripper"]["joints"].push_back(robot_.joint(j).name);
      joints += (joints.empty() ? "" : ", ") + robot_.joint(j).name;
    }
    arm["gripper"]["open"] = open_upper ? "upper" : "lower";
    arm["gripper"]["closed"] = open_upper ? "lower" : "upper";
    char why[160];
    std::snprintf(why, sizeof why, "the fingertips %.1f cm from the tool centre at the upper limits, %.1f cm at the lower", upper * 100,
                  lower * 100);
    Found("gripper " + name, joints + " (open at the " + (open_upper ? "upper" : "lower") + " limits)",
          std::abs(upper - lower) > 0.005 ? "likely" : "guess",
          why + (internal > 0 ? "; " + std::to_string(internal) + " joint(s) that move nothing of size left out" : std::string()));
  } else {
    Found("gripper " + name, "none", "sure", "no joint with limits moves below " + Name(wrist) + ": the arm holds nothing");
  }
  // Rest: the middle of each joint's range (continuous joints at 0).
  for (int j : c.joints) {
    const Joint& joint = robot_.joint(j);
    arm["rest"][joint.name] = joint.limits.has_position_limits ? Round((joint.limits.lower + joint.limits.upper) / 2) : 0.0;
  }
  return arm;
}

Result<ProposedProfile> Guesser::Run() {
  std::vector<Chain> chains = Chains();
  std::vector<Chain> arms, short_chains;
  for (Chain& c : chains) (c.joints.size() >= 4 ? arms : short_chains).push_back(c);
  if (arms.empty()) {
    std::string longest;
    size_t n = 0;
    for (const Chain& c : short_chains) {
      if (c.joints.size() > n) {
        n = c.joints.size();
        longest = robot_.joint(c.joints.front()).name;
      }
    }
    return InvalidInput("robot '" + robot_.name() + "' has no arm: no serial chain of 4 or more revolute joints (" +
                        (n == 0 ? std::string("it has no revolute joint outside a hand") :
                                  "the longest is " + std::to_string(n) + ", from " + longest) +
                        "); write a profile by hand (docs/profiles.md)");
  }
  // Sides: by name, else by where the tip is (left is +y of the robot).
  for (Chain& c : arms) {
    const std::string n = Lower(robot_.joint(c.joints.front()).name + " " + Name(c.tip));
    const bool right = n.find("right") != std::string::npos || n.rfind("r_", 0) == 0 || n.find(" r_") != std::string::npos;
    const bool left = n.find("left") != std::string::npos || n.rfind("l_", 0) == 0 || n.find(" l_") != std::string::npos;
    if (right != left) c.side = right ? "right" : "left";
  }
  if (arms.size() == 2 && (arms[0].side.empty() || arms[0].side == arms[1].side)) {
    const bool first_left = fk_.X_WL(arms[0].tip).translation().y() > fk_.X_WL(arms[1].tip).translation().y();
    arms[0].side = first_left ? "left" : "right";
    arms[1].side = first_left ? "right" : "left";
  }
  std::stable_sort(arms.begin(), arms.end(), [](const Chain& a, const Chain& b) { return a.side == "right" && b.side != "right"; });
  ordered_json p;
  p["$comment"] = "Proposed by `deimos profile` from " + robot_.source().filename().string() +
                  " (docs/profiles.md): check the choices it printed, then edit what it guessed.";
  p["robot"] = robot_.name();
  // The base: mobile when it has wheels or casters; its outline from the collision shapes fixed to the root.
  bool mobile = false;
  for (const Joint& j : robot_.joints()) mobile |= j.type != JointType::kFixed && Contains(j.name, {"wheel", "caster"});
  if (mobile) {
    Eigen::Vector2d lo(INFINITY, INFINITY), hi(-INFINITY, -INFINITY);
    for (int l : Below(0, true)) {
      for (const model::Collision& c : robot_.link(l).collisions) {
        const model::Geometry& g = c.geometry;
        Eigen::Vector3d half;
        if (g.type == model::GeometryType::kBox) {
          half = g.box_size / 2;
        } else if (g.type == model::GeometryType::kCylinder) {
          half = Eigen::Vector3d(g.radius, g.radius, g.length / 2);
        } else if (g.type == model::GeometryType::kSphere) {
          half = Eigen::Vector3d::Constant(g.radius);
        } else {
          continue;  // meshes: not read here
        }
        const RigidTransform X = fk_.X_WL(l) * c.X_LG;
        for (int k = 0; k < 8; ++k) {
          const Eigen::Vector3d corner(k & 1 ? half.x() : -half.x(), k & 2 ? half.y() : -half.y(), k & 4 ? half.z() : -half.z());
          const Eigen::Vector2d xy = (X * corner).head<2>();
          lo = lo.cwiseMin(xy);
          hi = hi.cwiseMax(xy);
        }
      }
    }
    const bool outlined = std::isfinite(lo.x());
    if (!outlined) {
      lo = Eigen::Vector2d(-0.3, -0.3);
      hi = Eigen::Vector2d(0.3, 0.3);
    }
    p["base"]["footprint"] = {{Round(hi.x()), Round(hi.y())}, {Round(hi.x()), Round(lo.y())}, {Round(lo.x()), Round(lo.y())}, {Round(lo.x()), Round(hi.y())}};
    Found("base", "mobile", "likely", std::string("it has wheels or casters; outline ") +
                                          (outlined ? "the bounds of the base's collision boxes" : "a 0.6 m square (its base collides as meshes)"));
  } else {
    p["base"]["mode"] = "fixed";
    Found("base", "fixed", "likely", "no wheels or casters: a fixed base (it stays put; the person's walking moves only their view)");
  }
  // The torso: a vertical prismatic joint above every arm.
  for (int l = arms[0].root; l > 0; l = robot_.link(l).parent_link) {
    const int j = robot_.link(l).parent_joint;
    const Joint& joint = robot_.joint(j);
    if (joint.type != JointType::kPrismatic || !HasDof(joint) || std::abs(AxisW(j).z()) < 0.9) continue;
    const bool above_all = std::all_of(arms.begin(), arms.end(), [&](const Chain& c) { return robot_.JointPath(l, c.root).has_value(); });
    if (!above_all) continue;
    p["torso"]["joint"] = joint.name;
    Found("torso", joint.name, "sure", "a vertical prismatic joint above the arms");
    break;
  }
  if (!p.contains("torso")) Found("torso", "none", "sure", "no vertical prismatic joint above the arms");
  // The head: a short chain off the arms whose first joint turns about the vertical (pan), the
  // second about a horizontal axis (tilt).
  const Chain* head = nullptr;
  for (const Chain& c : short_chains) {
    if (std::abs(AxisW(c.joints[0]).z()) < 0.9 || Contains(robot_.joint(c.joints[0]).name, {"wheel", "caster"})) continue;
    if (c.joints.size() >= 2 && std::abs(AxisW(c.joints[1]).z()) > 0.1) continue;
    if (!head || fk_.X_WL(c.tip).translation().z() > fk_.X_WL(head->tip).translation().z()) head = &c;
  }
  // The eye: a colour camera (not its optical frame) on the head, else anywhere, else the arms' root.
  auto camera = [&](int from) -> int {
    for (std::initializer_list<const char*> words : {std::initializer_list<const char*>{"rgb"}, {"camera", "eye"}}) {
      for (int l : Below(from)) {
        if (Contains(Name(l), words) && !Contains(Name(l), {"optical", "depth", "ir_"})) return l;
      }
    }
    return -1;
  };
  int eye = -1;
  std::string eye_why;
  if (head) {
    p["head"]["pan"] = robot_.joint(head->joints[0]).name;
    if (head->joints.size() >= 2) p["head"]["tilt"] = robot_.joint(head->joints[1]).name;
    Found("head", robot_.joint(head->joints[0]).name + (head->joints.size() >= 2 ? " (pan), " + robot_.joint(head->joints[1]).name + " (tilt)" : " (pan)"),
          head->joints.size() >= 2 ? "sure" : "likely", "a chain off the arms turning about the vertical, then about a horizontal axis");
    eye = camera(head->tip);
    eye_why = eye >= 0 ? "a colour camera on the head" : "the head's last link (no camera named on it)";
    if (eye < 0) eye = head->tip;
  } else {
    Found("head", "none", "likely", "no pan/tilt chain apart from the arms: the person's view does not turn the robot");
    eye = camera(0);
    eye_why = eye >= 0 ? "a camera on the robot" : "the arms' root (no head, no camera): the person looks from the base";
    if (eye < 0) eye = arms[0].root;
  }
  p["head"]["eye_link"] = Name(eye);
  Found("eye", Name(eye), head && eye_why.rfind("a colour", 0) == 0 ? "likely" : "guess", eye_why);
  // Envelopes: collision boxes round a part for planners.
  for (const model::Link& link : robot_.links()) {
    if (Contains(link.name, {"safety_box", "envelope"}) && !link.collisions.empty()) p["envelopes"].push_back(link.name);
  }
  if (p.contains("envelopes")) Found("envelopes", p["envelopes"].dump(), "likely", "links named as safety boxes: left out of the simulation");
  // The arms: one each for the person's hands; one arm goes to the right hand (the person may
  // choose the other in the client).
  for (size_t a = 0; a < arms.size() && a < 2; ++a) {
    const std::string side = arms.size() == 1 ? "arm" : arms[a].side;
    const int hand = arms.size() == 1 ? 1 : (arms[a].side == "left" ? 0 : 1);
    p["arms"].push_back(Arm(arms[a], side, hand));
  }
  if (arms.size() > 2) Found("arms", std::to_string(arms.size()) + " found, the first 2 used", "guess", "a person has two hands");
  Found("rest", "the middle of each arm joint's range", "guess", "edit the rest posture to one the robot stands in safely");
  ProposedProfile out;
  out.json = p.dump(2) + "\n";
  out.findings = std::move(findings_);
  // The proposal must be a profile like a written one.
  auto check = ParseProfile(out.json, "proposed profile", robot_);
  if (!check.ok()) return Error{ErrorCode::kUnsupported, "the proposed profile does not load (a bug of deimos profile): " + check.error().message};
  return out;
}

}  // namespace

Result<ProposedProfile> ProposeProfile(const model::RobotModel& robot) { return Guesser(robot).Run(); }

}  // namespace deimos::embody
