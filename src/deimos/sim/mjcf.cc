#include "deimos/sim/mjcf.h"

#include "deimos/kinematics/forward_kinematics.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <sstream>

namespace deimos::sim {

namespace {

constexpr double kMinMass = 1e-3;     // kg
constexpr double kMinInertia = 1e-7;  // kg m^2

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", std::abs(v) < 1e-15 ? 0.0 : v);
  return buf;
}

std::string Pose(const RigidTransform& X) {
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d& p = X.translation();
  return "pos=\"" + Num(p.x()) + " " + Num(p.y()) + " " + Num(p.z()) + "\" quat=\"" + Num(q.w()) + " " + Num(q.x()) +
         " " + Num(q.y()) + " " + Num(q.z()) + "\"";
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '"' ? std::string("&quot;") : c == '<' ? std::string("&lt;") : c == '&' ? std::string("&amp;") : std::string(1, c);
  return out;
}

// MuJoCo wants positive masses and physical principal moments.
std::string Inertial(const model::Inertial& in) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(in.I_CC);
  Eigen::Vector3d d = eig.eigenvalues().cwiseMax(kMinInertia);
  Eigen::Matrix3d V = eig.eigenvectors();
  if (V.determinant() < 0) V.col(0) = -V.col(0);
  // Triangle inequality (each moment at most the sum of the others), with a margin so that
  // MuJoCo's own check passes in floating point.
  for (int pass = 0; pass < 3; ++pass) {
    for (int i = 0; i < 3; ++i) {
      const double others = d.sum() - d(i);
      if (d(i) >= others) d((i + 1) % 3) += (d(i) - others) * (1 + 1e-6) + 1e-12;
    }
  }
  RigidTransform X = in.X_LC;
  X.linear() = in.X_LC.linear() * V;
  return "<inertial " + Pose(X) + " mass=\"" + Num(std::max(in.mass, kMinMass)) + "\" diaginertia=\"" + Num(d(0)) + " " +
         Num(d(1)) + " " + Num(d(2)) + "\"/>";
}

class Writer {
 public:
  std::ostringstream out;
  std::string error;
  std::vector<std::string> meshes;  // <asset> entries
  std::map<std::string, std::string> mesh_names;  // file and scale -> its asset's name
  std::function<Result<std::vector<Eigen::Vector3f>>(const std::filesystem::path&)> read_mesh;
  double default_mass = kMinMass;   // moving links without an inertial
  bool moving_ = false;             // inside a body that a joint moves

  // The <mesh> asset of a collision mesh file: STL and OBJ by path, others as the vertices
  // `read_mesh` gives; none (and `error` set, the first time) if it cannot be made.
  std::optional<std::string> MeshAsset(const model::Link& link, const std::filesystem::path& path, const std::string& ext,
                                       const std::string& name, const std::string& scale) {
    if (ext == ".stl" || ext == ".obj") {
      return "<mesh name=\"" + name + "\" file=\"" + Escape(std::filesystem::absolute(path).string()) + scale;
    }
    auto vertices = read_mesh ? read_mesh(path) : Result<std::vector<Eigen::Vector3f>>(InvalidInput(""));
    if (!vertices.ok() || vertices->size() < 4) {
      if (error.empty()) {
        error = "link '" + link.name + "': collision mesh " + path.string() + ": " +
                (!read_mesh ? "MuJoCo 2.2 reads STL and OBJ collision meshes, not this (`deimos simplify` turns meshes into primitives)"
                 : !vertices.ok() ? vertices.error().message
                                  : "fewer than 4 vertices, no volume to collide");
      }
      return std::nullopt;
    }
    std::string v;
    v.reserve(vertices->size() * 30);
    for (const Eigen::Vector3f& p : *vertices) v += Num(p.x()) + " " + Num(p.y()) + " " + Num(p.z()) + " ";
    v.pop_back();
    return "<mesh name=\"" + name + "\" vertex=\"" + v + scale;
  }

  // The link's collision geometry, in the body that carries the link at X_BL.
  void Geoms(const model::Link& link, const std::string& prefix, const std::string& classname,
             const RigidTransform& X_BL = RigidTransform::Identity()) {
    int k = 0;
    for (const model::Collision& c : link.collisions) {
      const model::Geometry& g = c.geometry;
      std::string type, size;
      switch (g.type) {
        case model::GeometryType::kBox:
          type = "box";
          size = Num(g.box_size.x() / 2) + " " + Num(g.box_size.y() / 2) + " " + Num(g.box_size.z() / 2);
          break;
        case model::GeometryType::kCylinder:
          type = "cylinder";
          size = Num(g.radius) + " " + Num(g.length / 2);
          break;
        case model::GeometryType::kSphere:
          type = "sphere";
          size = Num(g.radius);
          break;
        case model::GeometryType::kMesh: {
          // MuJoCo 2.2 reads STL and OBJ (and collides their convex hull); other files are read
          // by `read_mesh` and written as their vertices. A file used twice is one asset.
          std::string ext = g.mesh_path.extension().string();
          std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
          if (g.mesh_path.empty()) continue;  // missing: reported when the model was loaded
          const std::string scale = "\" scale=\"" + Num(g.mesh_scale.x()) + " " + Num(g.mesh_scale.y()) + " " + Num(g.mesh_scale.z()) + "\"/>";
          auto [known, added] = mesh_names.try_emplace(g.mesh_path.string() + scale, "mesh" + std::to_string(meshes.size()));
          const std::string name = known->second;
          if (added) {
            auto asset = MeshAsset(link, g.mesh_path, ext, name, scale);
            if (!asset) {
              mesh_names.erase(known);
              continue;
            }
            meshes.push_back(std::move(*asset));
          }
          out << "      <geom name=\"" << Escape(prefix + link.name + "/" + std::to_string(k++)) << "\" class=\"" << classname
              << "\" type=\"mesh\" mesh=\"" << name << "\" " << Pose(X_BL * c.X_LG) << "/>\n";
          continue;
        }
      }
      out << "      <geom name=\"" << Escape(prefix + link.name + "/" + std::to_string(k++)) << "\" class=\"" << classname
          << "\" type=\"" << type << "\" size=\"" << size << "\" " << Pose(X_BL * c.X_LG) << "/>\n";
    }
  }

  void Body(const model::RobotModel& m, int link, const std::string& prefix, const std::string& classname) {
    const model::Link& l = m.link(link);
    RigidTransform X_PC = RigidTransform::Identity();
    const model::Joint* j = l.parent_joint >= 0 ? &m.joint(l.parent_joint) : nullptr;
    if (j) X_PC = j->X_PJ;  // the zero configuration: child frame = joint frame
    out << "    <body name=\"" << Escape(prefix + l.name) << "\" " << Pose(X_PC) << ">\n";
    if (j && j->type != model::JointType::kFixed) {
      const bool slide = j->type == model::JointType::kPrismatic;
      out << "      <joint name=\"" << Escape(prefix + j->name) << "\" type=\"" << (slide ? "slide" : "hinge") << "\" axis=\""
          << Num(j->axis.x()) << " " << Num(j->axis.y()) << " " << Num(j->axis.z()) << "\"";
      if (j->limits.has_position_limits) out << " range=\"" << Num(j->limits.lower) << " " << Num(j->limits.upper) << "\"";
      if (j->dynamics.damping > 0) out << " damping=\"" << Num(j->dynamics.damping) << "\"";
      if (j->dynamics.friction > 0) out << " frictionloss=\"" << Num(j->dynamics.friction) << "\"";
      out << "/>\n";
    }
    const bool moves = j && j->type != model::JointType::kFixed;
    if (l.inertial && l.inertial->mass > 0) {
      out << "      " << Inertial(*l.inertial) << "\n";
    } else if (moves) {
      model::Inertial tiny;
      tiny.mass = default_mass;
      tiny.I_CC = Eigen::Matrix3d::Identity() * std::max(kMinInertia, default_mass * 0.01);
      out << "      " << Inertial(tiny) << "\n";
    }
    // Furniture that a joint moves (a drawer and its handle) is in its own collision class.
    const std::string cls = classname == "world" && (moves || moving_) ? "part" : classname;
    const bool was_moving = moving_;
    moving_ = moving_ || moves;
    Geoms(l, prefix, cls);
    for (int cj : l.child_joints) Body(m, m.joint(cj).child_link, prefix, classname);
    moving_ = was_moving;
    out << "    </body>\n";
  }
};

}  // namespace

Result<std::string> GenerateMjcf(const WorldModel& world, const MjcfOptions& options, const model::RobotModel* robot) {
  Writer w;
  w.read_mesh = options.read_mesh;
  std::ostringstream& o = w.out;
  const int objects = static_cast<int>(world.objects.size());
  const int furniture_joints = world.furniture ? world.furniture->num_dofs() : 0;
  const int max_contacts = options.max_contacts > 0 ? options.max_contacts : 60 + 30 * objects;
  const int max_constraints = options.max_constraints > 0 ? options.max_constraints : 250 + 100 * objects + 2 * furniture_joints;
  o << "<mujoco model=\"" << Escape(world.name) << "\">\n"
    << "  <compiler angle=\"radian\" autolimits=\"true\" boundmass=\"" << kMinMass << "\" boundinertia=\"" << kMinInertia
    << "\"/>\n"
    << "  <option timestep=\"" << Num(options.timestep) << "\" gravity=\"0 0 -9.81\" cone=\"elliptic\" impratio=\"10\"/>\n"
    << "  <size nconmax=\"" << max_contacts << "\" njmax=\"" << max_constraints << "\"/>\n"
    << "  <default>\n"
    // Collision classes, one bit each: static furniture (1), robot (2), objects (4), moving
    // furniture parts (8). Objects touch everything; the robot touches all but itself; moving
    // parts touch the robot and objects but not the furniture they slide in (their boxes,
    // derived from meshes, overlap the carcass).
    << "    <default class=\"world\"><geom contype=\"1\" conaffinity=\"0\" condim=\"3\" friction=\"0.8 0.01 0.001\"/></default>\n"
    << "    <default class=\"part\"><geom contype=\"8\" conaffinity=\"6\" condim=\"3\" friction=\"0.8 0.01 0.001\"/></default>\n"
    << "    <default class=\"robot\"><geom contype=\"2\" conaffinity=\"13\" condim=\"4\" friction=\"1.0 0.01 0.001\" "
       "solref=\"0.004 1\"/></default>\n"
    << "    <default class=\"object\"><geom contype=\"4\" conaffinity=\"15\" condim=\"4\" friction=\"1.0 0.01 0.001\" "
       "solref=\"0.004 1\"/></default>\n"
    << "  </default>\n"
    << "  <worldbody>\n";
  if (world.floor) o << "    <geom name=\"floor\" class=\"world\" type=\"plane\" size=\"0 0 1\"/>\n";
  const std::string furniture_prefix = world.furniture->name() + "/";
  // A drawer or door without mass properties moves like something of 1 kg, not 1 g.
  w.default_mass = 1.0;
  w.Body(*world.furniture, world.furniture->root_link(), furniture_prefix, "world");
  w.default_mass = kMinMass;
  for (const WorldObject& obj : world.objects) {
    const model::Link& l = obj.model->link(0);
    o << "    <body name=\"" << Escape(obj.name) << "\" " << Pose(obj.X_WO_spawn) << ">\n"
      << "      <freejoint name=\"" << Escape(obj.name) << "/free\"/>\n";
    if (l.inertial && l.inertial->mass > 0) {
      o << "      " << Inertial(*l.inertial) << "\n";
    } else {
      return InvalidInput("object '" + obj.name + "' (" + obj.model->source().string() + ") has no mass");
    }
    w.Geoms(l, obj.name + "/", "object");
    o << "    </body>\n";
  }
  if (robot) {
    // The robot is kinematic. Its base moves in the plane on three joints (x, y, yaw) whose
    // positions and velocities the simulation sets, so MuJoCo knows how fast it goes and pushes
    // what it drives into (a mocap body would tunnel through a thin cup wall). Every other link is
    // a mocap body placed where our forward kinematics says: MuJoCo then spends nothing on the
    // arms' dynamics (60-odd joints made its constraint solver three times slower) and collides
    // them with everything that moves; their contacts with static furniture, which MuJoCo skips
    // for mocap bodies, the simulation finds itself.
    const model::Link& root = robot->link(robot->root_link());
    o << "    <body name=\"" << Escape("robot/" + root.name) << "\" pos=\"0 0 " << Num(world.X_WB_start.translation().z()) << "\">\n"
      << "      <joint name=\"robot/base_x\" type=\"slide\" axis=\"1 0 0\"/>\n"
      << "      <joint name=\"robot/base_y\" type=\"slide\" axis=\"0 1 0\"/>\n"
      << "      <joint name=\"robot/base_yaw\" type=\"hinge\" axis=\"0 0 1\"/>\n";
    model::Inertial heavy;  // heavy, so contacts barely disturb it between steps
    heavy.mass = 100;
    heavy.I_CC = Eigen::Matrix3d::Identity() * 10;
    o << "      " << Inertial(heavy) << "\n";
    // The links fixed to the root (a PR2's base_link under base_footprint) collide as part of
    // the base.
    kinematics::KinematicsData fk(*robot);
    kinematics::ForwardKinematics(*robot, fk, robot->ZeroConfiguration());
    std::vector<bool> on_base(robot->num_links(), false), envelope(robot->num_links(), false);
    for (const std::string& name : options.envelopes) {
      if (auto l = robot->FindLink(name)) envelope[*l] = true;
    }
    for (int l = 0; l < robot->num_links(); ++l) {
      const model::Link& link = robot->link(l);
      on_base[l] = l == robot->root_link() ||
                   (on_base[link.parent_link] && robot->joint(link.parent_joint).type == model::JointType::kFixed);
      if (on_base[l] && !envelope[l]) w.Geoms(link, "robot/", "robot", fk.X_WL(l));
    }
    o << "    </body>\n";
    kinematics::ForwardKinematics(*robot, fk, robot->ZeroConfiguration(), world.X_WB_start);
    // A link without collision geometry of its own gets no body: MuJoCo would only move it
    // (a PR2 has 46 such frames; a tenth of a physics step went to them). Its pose is our FK's.
    for (int l = 0; l < robot->num_links(); ++l) {
      const model::Link& link = robot->link(l);
      if (on_base[l] || envelope[l] || link.collisions.empty()) continue;
      o << "    <body name=\"" << Escape("robot/" + link.name) << "\" mocap=\"true\" " << Pose(fk.X_WL(l)) << ">\n";
      w.Geoms(link, "robot/", "robot");
      o << "    </body>\n";
    }
  }
  o << "  </worldbody>\n";
  if (!w.meshes.empty()) {
    o << "  <asset>\n";
    for (const std::string& m : w.meshes) o << "    " << m << "\n";
    o << "  </asset>\n";
  }
  // Mimic joints of the furniture follow their leaders.
  bool equality = false;
  for (const model::Joint& j : world.furniture->joints()) {
    if (!j.mimic) continue;
    if (!equality) o << "  <equality>\n";
    equality = true;
    o << "    <joint joint1=\"" << Escape(furniture_prefix + j.name) << "\" joint2=\""
      << Escape(furniture_prefix + world.furniture->joint(j.mimic->leader).name) << "\" polycoef=\"" << Num(j.mimic->offset)
      << " " << Num(j.mimic->multiplier) << " 0 0 0\"/>\n";
  }
  if (equality) o << "  </equality>\n";
  o << "</mujoco>\n";
  if (!w.error.empty()) return Error{ErrorCode::kUnsupported, world.source.string() + ": " + w.error};
  return o.str();
}

}  // namespace deimos::sim
