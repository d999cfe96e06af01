// deimos inspect: what a robot description contains, and everything wrong with it.
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "cli_common.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/topology.h"

namespace deimos::app {

namespace {

struct InspectArgs {
  RobotArgs robot;
  bool json = false;
  bool fk = false;
  std::vector<std::string> pose;
};

std::string Num(double v) {
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

Json Vec(const Eigen::VectorXd& v) {
  Json a = Json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

void PrintTree(const model::RobotModel& robot, int link, const std::string& prefix, std::ostream& out) {
  const auto& children = robot.link(link).child_joints;
  for (size_t c = 0; c < children.size(); ++c) {
    const model::Joint& j = robot.joint(children[c]);
    const bool last = c + 1 == children.size();
    out << prefix << (last ? "└─ " : "├─ ") << robot.link(j.child_link).name << "  (" << j.name << ", "
        << model::ToString(j.type) << (j.mimic ? ", mimic" : "") << ")\n";
    PrintTree(robot, j.child_link, prefix + (last ? "   " : "│  "), out);
  }
}

int Run(const InspectArgs& args) {
  Diagnostics diagnostics;
  auto robot = LoadRobot(args.robot, diagnostics);
  if (!robot) {
    if (args.json) {
      Json out{{"loaded", false}, {"source", args.robot.urdf.string()}, {"diagnostics", DiagnosticsJson(diagnostics)}};
      std::cout << out.dump(2) << "\n";
    }
    std::cerr << diagnostics.Format();
    std::cerr << "deimos inspect: " << args.robot.urdf.string() << " did not load\n";
    return 1;
  }
  std::vector<double> q = robot->ZeroConfiguration();
  if (auto bad = ApplyPose(*robot, args.pose, q)) {
    std::cerr << "deimos inspect: " << *bad << "\n";
    return 2;
  }
  std::map<std::string, int> by_type;
  for (const model::Joint& j : robot->joints()) by_type[std::string(model::ToString(j.type))]++;
  const auto chains = model::SuggestArmChains(*robot);
  kinematics::KinematicsData data(*robot);
  if (args.fk) kinematics::ForwardKinematics(*robot, data, q);

  if (args.json) {
    Json out;
    out["loaded"] = true;
    out["name"] = robot->name();
    out["source"] = args.robot.urdf.string();
    out["root"] = robot->link(0).name;
    out["links"] = robot->num_links();
    out["joints"] = robot->num_joints();
    out["joint_types"] = Json(by_type);
    Json dofs = Json::array();
    for (const model::Dof& d : robot->dofs()) {
      dofs.push_back({{"name", d.name},
                      {"type", std::string(model::ToString(d.type))},
                      {"lower", d.bounded ? Json(d.lower) : Json(nullptr)},
                      {"upper", d.bounded ? Json(d.upper) : Json(nullptr)}});
    }
    out["dofs"] = dofs;
    Json mimic = Json::array();
    for (const model::Joint& j : robot->joints()) {
      if (!j.mimic) continue;
      mimic.push_back({{"joint", j.name},
                       {"leader", robot->joint(j.mimic->leader).name},
                       {"multiplier", j.mimic->multiplier},
                       {"offset", j.mimic->offset}});
    }
    out["mimic"] = mimic;
    Json tree = Json::array();
    for (const model::Link& l : robot->links()) {
      Json node{{"link", l.name}};
      node["parent"] = l.parent_link < 0 ? Json(nullptr) : Json(robot->link(l.parent_link).name);
      node["joint"] = l.parent_joint < 0 ? Json(nullptr) : Json(robot->joint(l.parent_joint).name);
      node["joint_type"] =
          l.parent_joint < 0 ? Json(nullptr) : Json(std::string(model::ToString(robot->joint(l.parent_joint).type)));
      tree.push_back(node);
    }
    out["tree"] = tree;
    Json jc = Json::array();
    for (const auto& c : chains) {
      jc.push_back({{"root", robot->link(c.root_link).name}, {"tip", robot->link(c.tip_link).name}, {"dofs", c.dofs}});
    }
    out["chains"] = jc;
    out["diagnostics"] = DiagnosticsJson(diagnostics);
    // What was repaired rather than refused (URDFs other tools load), each with its location.
    Json repairs = Json::array();
    for (const Json& d : out["diagnostics"]) {
      if (d.contains("repair")) repairs.push_back(d);
    }
    out["repairs"] = std::move(repairs);
    if (args.fk) {
      Json poses = Json::object();
      for (int l = 0; l < robot->num_links(); ++l) {
        const RigidTransform& X = data.X_WL(l);
        poses[robot->link(l).name] = {{"xyz", Vec(X.translation())}, {"quat_xyzw", Vec(QuaternionXyzw(X))}};
      }
      out["poses"] = poses;
    }
    std::cout << out.dump(2) << "\n";
    return 0;
  }

  std::ostream& o = std::cout;
  o << "robot '" << robot->name() << "'  (" << args.robot.urdf.string() << ")\n";
  o << "links " << robot->num_links() << ", joints " << robot->num_joints() << ":";
  for (const auto& [type, count] : by_type) o << " " << count << " " << type;
  o << "\nroot " << robot->link(0).name << "\n\n";
  o << "degrees of freedom (" << robot->num_dofs() << "):\n";
  for (int i = 0; i < robot->num_dofs(); ++i) {
    const model::Dof& d = robot->dofs()[i];
    o << "  " << std::setw(3) << i << "  " << std::left << std::setw(34) << d.name << std::setw(11)
      << model::ToString(d.type) << std::right;
    if (d.bounded) {
      o << "[" << Num(d.lower) << ", " << Num(d.upper) << "]";
    } else {
      o << "unbounded";
    }
    o << "\n";
  }
  bool any_mimic = false;
  for (const model::Joint& j : robot->joints()) {
    if (!j.mimic) continue;
    if (!any_mimic) o << "\nmimic joints:\n";
    any_mimic = true;
    o << "  " << j.name << " = " << Num(j.mimic->multiplier) << " * " << robot->joint(j.mimic->leader).name
      << " + " << Num(j.mimic->offset) << "\n";
  }
  o << "\nsuggested arm chains:\n";
  if (chains.empty()) o << "  (none with 4 or more DOFs)\n";
  for (const auto& c : chains) {
    o << "  " << robot->link(c.root_link).name << " -> " << robot->link(c.tip_link).name << "  (" << c.dofs
      << " DOF)\n";
  }
  o << "\ntree:\n" << robot->link(0).name << "\n";
  PrintTree(*robot, 0, "", o);
  if (args.fk) {
    o << "\nlink poses (xyz m, quaternion xyzw):\n";
    for (int l = 0; l < robot->num_links(); ++l) {
      const RigidTransform& X = data.X_WL(l);
      const Eigen::Vector4d quat = QuaternionXyzw(X);
      o << "  " << std::left << std::setw(34) << robot->link(l).name << std::right << std::fixed
        << std::setprecision(6);
      for (int k = 0; k < 3; ++k) o << std::setw(11) << X.translation()(k);
      o << "   ";
      for (int k = 0; k < 4; ++k) o << std::setw(10) << quat(k);
      o << std::defaultfloat << "\n";
    }
  }
  o << "\ndiagnostics: " << diagnostics.Count(Severity::kError) << " errors, "
    << diagnostics.Count(Severity::kWarning) << " warnings\n";
  o << diagnostics.Format();
  return 0;
}

}  // namespace

void AddInspectCommand(CLI::App& app) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* cmd = app.add_subcommand("inspect", "Show what a URDF contains: counts, DOFs, tree, chains, diagnostics");
  AddRobotArgs(*cmd, args->robot);
  cmd->add_flag("--json", args->json, "machine-readable output (documented in docs/cli.md)");
  cmd->add_flag("--fk", args->fk, "add the world pose of every link");
  cmd->add_option("--pose", args->pose, "JOINT=VALUE for --fk (repeatable; the other DOFs at zero, clamped into their limits)");
  cmd->callback([args] { throw ExitCode{Run(*args)}; });
}

}  // namespace deimos::app
