#include "deimos/sim/simulation.h"
#include "deimos/sim/geom_box.h"

#include <mujoco/mujoco.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace deimos::sim {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// (x, y, yaw) of a base pose.
Eigen::Vector3d Planar(const RigidTransform& X) {
  return {X.translation().x(), X.translation().y(), YawOf(X)};
}

RigidTransform BodyPose(const mjData* d, int b) {
  const mjtNum* p = d->xpos + 3 * b;
  const mjtNum* q = d->xquat + 4 * b;
  return MakeTransform(Eigen::Vector3d(p[0], p[1], p[2]), q[1], q[2], q[3], q[0]);
}

// MuJoCo prints warnings through a global handler; keep them off stdout (the simulation
// reports what matters as events and errors).
void QuietWarning(const char*) {}

// The friction and damping of SimOptions::furniture_hold for every furniture joint whose URDF
// gives no <dynamics>, from the compiled model: the mass each joint carries (its subtree, with
// the masses MuJoCo gave bodies from their geometry) and where its centre is at the start.
void HoldFurnitureAtRest(mjModel* m, const WorldModel& world, const std::string& prefix, const SimOptions& o) {
  mjData* d = nullptr;
  const Eigen::Vector3d g(m->opt.gravity[0], m->opt.gravity[1], m->opt.gravity[2]);
  for (const model::Joint& joint : world.furniture->joints()) {
    if (joint.q_start < 0 || joint.dynamics.given) continue;
    const int j = mj_name2id(m, mjOBJ_JOINT, (prefix + joint.name).c_str());
    if (j < 0) continue;
    if (!d) {
      d = mj_makeData(m);
      mj_forward(m, d);
    }
    const int b = m->jnt_bodyid[j];
    const double mass = m->body_subtreemass[b];
    const Eigen::Vector3d a(d->xaxis[3 * j], d->xaxis[3 * j + 1], d->xaxis[3 * j + 2]);
    double load = 0;
    if (m->jnt_type[j] == mjJNT_HINGE) {
      // The torque of gravity about the axis is largest where the centre is level with it: the
      // centre's distance from the axis times the weight across the axis.
      const Eigen::Vector3d c(d->subtree_com[3 * b], d->subtree_com[3 * b + 1], d->subtree_com[3 * b + 2]);
      const Eigen::Vector3d anchor(d->xanchor[3 * j], d->xanchor[3 * j + 1], d->xanchor[3 * j + 2]);
      const Eigen::Vector3d r = c - anchor;
      load = mass * (r - r.dot(a) * a).norm() * (g - g.dot(a) * a).norm();
    } else if (m->jnt_type[j] == mjJNT_SLIDE) {
      load = mass * std::abs(g.dot(a));
    }
    const int dof = m->jnt_dofadr[j];
    m->dof_frictionloss[dof] = std::max(o.furniture_min_friction, o.furniture_hold * load);
    m->dof_damping[dof] = o.furniture_damping;
    // A near-hard friction constraint: MuJoCo's default softness lets a loaded joint creep
    // (a door turned 0.2 rad in a minute), a hinge does not.
    m->dof_solimp[mjNIMP * dof + 0] = 0.999;
    m->dof_solimp[mjNIMP * dof + 1] = 0.9999;
  }
  if (d) mj_deleteData(d);
}

}  // namespace

std::string_view ToString(EventType type) {
  switch (type) {
    case EventType::kCollisionBegin: return "collision_begin";
    case EventType::kCollisionEnd: return "collision_end";
    case EventType::kSupportBegin: return "support_begin";
    case EventType::kSupportEnd: return "support_end";
    case EventType::kGraspBegin: return "grasp_begin";
    case EventType::kGraspEnd: return "grasp_end";
    case EventType::kDropped: return "dropped";
    case EventType::kFellToFloor: return "fell_to_floor";
    case EventType::kPhysicsRecovered: return "physics_recovered";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// SimModel

Result<std::shared_ptr<const SimModel>> SimModel::Create(const WorldModel& world,
                                                         std::shared_ptr<const model::RobotModel> robot,
                                                         std::vector<GripperSpec> grippers, const SimOptions& options) {
  if (!grippers.empty() && !robot) return InvalidInput("grippers without a robot");
  for (const GripperSpec& g : grippers) {
    if (g.dofs.empty() || g.open.size() != g.dofs.size() || g.closed.size() != g.dofs.size()) {
      return InvalidInput("gripper '" + g.name + "': expected as many open and closed values as DOFs (at least one)");
    }
    for (int dof : g.dofs) {
      if (dof < 0 || dof >= robot->num_dofs()) {
        return InvalidInput("gripper '" + g.name + "': DOF " + std::to_string(dof) + " is not in the robot");
      }
    }
  }
  auto mjcf = GenerateMjcf(world, options.mjcf, robot.get());
  if (!mjcf.ok()) return mjcf.error();
  // MuJoCo 2.2 reads MJCF from a file.
  static std::atomic<int> counter{0};
  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("deimos_" + std::to_string(getpid()) + "_" + std::to_string(counter++) + ".xml");
  {
    std::ofstream out(file);
    out << *mjcf;
    if (!out.flush()) return Error{ErrorCode::kIo, "cannot write " + file.string()};
  }
  mju_user_warning = QuietWarning;
  char error[1024] = "";
  static std::mutex load_mutex;  // MuJoCo 2.2 does not promise a thread-safe XML loader
  mjModel* m = nullptr;
  {
    std::lock_guard<std::mutex> lock(load_mutex);
    m = mj_loadXML(file.c_str(), nullptr, error, sizeof error);
  }
  std::filesystem::remove(file);
  if (!m) return InvalidInput(world.source.string() + ": MuJoCo rejected the generated model: " + error);
  auto sim = std::shared_ptr<SimModel>(new SimModel());
  sim->model_ = m;
  sim->world_ = world;
  sim->options_ = options;
  sim->mjcf_ = std::move(mjcf).value();
  sim->furniture_prefix_ = world.furniture->name() + "/";
  sim->body_object_.assign(m->nbody, -1);
  for (const WorldObject& o : world.objects) {
    const int b = mj_name2id(m, mjOBJ_BODY, o.name.c_str());
    const int j = m->body_jntadr[b];
    sim->body_object_[b] = sim->num_objects();
    sim->object_body_.push_back(b);
    sim->object_qpos_.push_back(m->jnt_qposadr[j]);
    sim->object_dof_.push_back(m->jnt_dofadr[j]);
  }
  sim->body_robot_link_.assign(m->nbody, -1);
  sim->body_furniture_link_.assign(m->nbody, -1);
  sim->body_gripper_.assign(m->nbody, -1);
  sim->body_finger_.assign(m->nbody, -1);
  sim->body_part_.assign(m->nbody, -1);
  if (world.floor) sim->body_furniture_link_[0] = world.furniture->root_link();  // the ground plane
  HoldFurnitureAtRest(m, world, sim->furniture_prefix_, options);
  for (const model::Dof& dof : world.furniture->dofs()) {
    const int j = mj_name2id(m, mjOBJ_JOINT, (sim->furniture_prefix_ + world.furniture->joint(dof.joint).name).c_str());
    sim->furniture_dof_qpos_.push_back(j >= 0 ? m->jnt_qposadr[j] : -1);
  }
  for (int l = 0; l < world.furniture->num_links(); ++l) {
    const int b = mj_name2id(m, mjOBJ_BODY, (sim->furniture_prefix_ + world.furniture->link(l).name).c_str());
    if (b < 0) continue;
    sim->body_furniture_link_[b] = l;
    // Parents come first in the body list. A part: a body with a joint and what is fixed to it.
    sim->body_part_[b] = m->body_jntnum[b] > 0 ? b : m->body_parentid[b] > 0 ? sim->body_part_[m->body_parentid[b]] : -1;
  }
  if (!robot) return std::shared_ptr<const SimModel>(std::move(sim));

  sim->robot_ = robot;
  std::vector<int> link_body(robot->num_links(), -1);
  sim->link_mocap_.assign(robot->num_links(), -1);
  for (int l = 0; l < robot->num_links(); ++l) {
    link_body[l] = mj_name2id(m, mjOBJ_BODY, ("robot/" + robot->link(l).name).c_str());
    if (link_body[l] < 0) continue;  // no geometry of its own: no body (its pose is our FK's)
    sim->body_robot_link_[link_body[l]] = l;
    sim->link_mocap_[l] = m->body_mocapid[link_body[l]];
  }
  sim->link_body_ = link_body;
  sim->geom_robot_link_.assign(m->ngeom, -1);
  for (int g = 0; g < m->ngeom; ++g) {  // named robot/<link>/<k>
    if (sim->body_robot_link_[m->geom_bodyid[g]] < 0) continue;
    const std::string name = mj_id2name(m, mjOBJ_GEOM, g);
    const size_t slash = name.rfind('/');
    if (auto l = robot->FindLink(name.substr(6, slash - 6))) sim->geom_robot_link_[g] = *l;
  }
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->body_mocapid[m->geom_bodyid[g]] >= 0) sim->robot_geoms_.push_back(g);
  }
  for (int k = 0; k < 3; ++k) {
    const char* names[] = {"robot/base_x", "robot/base_y", "robot/base_yaw"};
    const int id = mj_name2id(m, mjOBJ_JOINT, names[k]);
    sim->base_qpos_[k] = m->jnt_qposadr[id];
    sim->base_dof_[k] = m->jnt_dofadr[id];
  }
  // Which gripper's DOFs move each joint (directly or as a mimic of one).
  sim->dof_gripper_.assign(robot->num_dofs(), -1);
  for (size_t g = 0; g < grippers.size(); ++g) {
    for (int dof : grippers[g].dofs) sim->dof_gripper_[dof] = static_cast<int>(g);
  }
  std::vector<int> joint_gripper(robot->num_joints(), -1);
  for (int j = 0; j < robot->num_joints(); ++j) {
    const model::Joint& joint = robot->joint(j);
    const int dof = robot->joint(joint.mimic ? joint.mimic->leader : j).q_start;
    if (dof >= 0) joint_gripper[j] = sim->dof_gripper_[dof];
  }
  // Fingers: each subtree hanging from a joint of the gripper whose parent link the gripper
  // does not move. The palm is where the fingers meet: the nearest link above all of them (a
  // parallel gripper's fingers hang from the palm itself; a hand's, like TIAGo's Hey5, from
  // links of their own that no gripper DOF moves). Links are in depth-first order, so a
  // parent's finger is known before its child's.
  std::vector<int> link_finger(robot->num_links(), -1);
  auto ancestors = [&](int l) {
    std::vector<int> up;
    for (; l >= 0; l = robot->link(l).parent_link) up.push_back(l);
    return up;
  };
  for (size_t g = 0; g < grippers.size(); ++g) {
    Gripper gripper{grippers[g]};
    std::vector<int> palm_path;  // the palm candidate and its ancestors, nearest first
    for (int l = 0; l < robot->num_links(); ++l) {
      const model::Link& link = robot->link(l);
      if (link.parent_joint < 0) continue;
      if (link_finger[link.parent_link] >= 0) {  // below a finger of this gripper
        link_finger[l] = link_finger[link.parent_link];
      } else if (joint_gripper[link.parent_joint] == static_cast<int>(g)) {
        const std::vector<int> up = ancestors(link.parent_link);
        if (palm_path.empty()) {
          palm_path = up;
        } else {  // keep the common part
          auto it = std::find_first_of(palm_path.begin(), palm_path.end(), up.begin(), up.end());
          palm_path.erase(palm_path.begin(), it);
        }
        link_finger[l] = gripper.num_fingers++;
      } else {
        continue;
      }
      if (link_body[l] < 0) continue;  // a finger's frame without geometry touches nothing
      sim->body_gripper_[link_body[l]] = static_cast<int>(g);
      sim->body_finger_[link_body[l]] = link_finger[l];
    }
    if (!palm_path.empty()) gripper.palm_link = palm_path.front();
    if (gripper.num_fingers < 2) {
      return InvalidInput("gripper '" + gripper.spec.name + "': its DOFs move " + std::to_string(gripper.num_fingers) +
                          " finger(s); a grasp needs two");
    }
    // A hand holds what is between its palm and a finger: two fingers on the same side of an
    // object (the Hey5's index and middle finger pressing a spoon on the counter) hold nothing.
    if (gripper.num_fingers >= 3) {
      const int palm_body = link_body[gripper.palm_link];
      if (palm_body >= 0 && sim->body_gripper_[palm_body] < 0) {
        gripper.palm_slot = gripper.num_fingers;
        sim->body_gripper_[palm_body] = static_cast<int>(g);
        sim->body_finger_[palm_body] = gripper.palm_slot;
      }
    }
    sim->grippers_.push_back(std::move(gripper));
    std::fill(link_finger.begin(), link_finger.end(), -1);
  }
  sim->FindStaticGeoms();
  return std::shared_ptr<const SimModel>(std::move(sim));
}

namespace {

using internal::GeomBox;
using internal::NarrowPhase;

bool CanCollide(const mjModel* m, int g1, int g2) {
  return (m->geom_contype[g1] & m->geom_conaffinity[g2]) || (m->geom_contype[g2] & m->geom_conaffinity[g1]);
}

}  // namespace

void SimModel::FindStaticGeoms() {
  if (!robot_) return;
  mjData* d = mj_makeData(model_);
  mj_forward(model_, d);
  for (int g = 0; g < model_->ngeom; ++g) {
    const int b = model_->geom_bodyid[g];
    if (body_furniture_link_[b] < 0 || body_part_[b] >= 0) continue;  // not furniture, or it moves
    StaticGeom sg{g, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    GeomBox(model_, d, g, sg.lo, sg.hi);
    static_geoms_.push_back(sg);
  }
  object_geoms_.resize(num_objects());
  for (int g = 0; g < model_->ngeom; ++g) {
    const int b = model_->geom_bodyid[g];
    if (geom_robot_link_[g] >= 0) mover_geoms_.push_back(g);
    if (body_object_[b] >= 0 || body_part_[b] >= 0) physics_geoms_.push_back(g);
    if (body_object_[b] >= 0) object_geoms_[body_object_[b]].push_back(g);
  }
  mj_deleteData(d);
}

SimModel::~SimModel() {
  if (model_) mj_deleteModel(model_);
}

double SimModel::timestep() const { return model_->opt.timestep; }

// ---------------------------------------------------------------------------------------------
// WorldState

WorldState::WorldState(std::shared_ptr<const SimModel> model) : model_(std::move(model)), m_(model_->model_) {
  data_ = mj_makeData(m_);
  if (!data_) throw std::bad_alloc();
  const int n = model_->num_objects();
  released_height_.assign(n, kNaN);
  on_floor_.assign(n, false);
  held_.resize(model_->num_grippers());
  int fingers = 0;
  for (const auto& g : model_->grippers_) fingers = std::max(fingers, g.num_fingers + (g.palm_slot >= 0 ? 1 : 0));
  finger_touch_.assign(fingers, -1);
  finger_push_.assign(fingers, Eigen::Vector3d::Zero());
  contacts_.reserve(64);
  previous_contacts_.reserve(64);
  part_contacts_.reserve(64);
  supports_.reserve(2 * n + 8);
  seen_.reserve(2 * n + 8);
  events_.reserve(64);
  movers_.reserve(m_->ngeom);
  resting_.reserve(m_->ngeom);
  tick_qvel_.assign(m_->nv, 0);
  if (const model::RobotModel* robot = model_->robot()) {
    fk_ = std::make_unique<kinematics::KinematicsData>(*robot);
    q_from_ = q_to_ = q_step_ = robot->ZeroConfiguration();
    narrow_.resize(sizeof(mjContact) * mjMAXCONPAIR);
  }
  Reset();
}

WorldState::~WorldState() {
  if (data_) mj_deleteData(data_);
}

void WorldState::Reset() {
  mj_resetData(m_, data_);
  for (Held& h : held_) h = Held{};
  std::fill(released_height_.begin(), released_height_.end(), kNaN);
  std::fill(on_floor_.begin(), on_floor_.end(), false);
  pulled_ = false;
  tick_seconds_ = 0;
  std::fill(std::begin(warning_time_), std::end(warning_time_), -1.0);
  contacts_.clear();
  part_contacts_.clear();
  supports_.clear();
  events_.clear();
  if (const model::RobotModel* robot = model_->robot()) {
    X_WB_from_ = X_WB_to_ = model_->world().X_WB_start;
    q_from_ = q_to_ = robot->ZeroConfiguration();
    ApplyRobot(1.0);
  }
  mj_forward(m_, data_);
}

void WorldState::PlaceRobot(const RigidTransform& X_WB, std::span<const double> q) {
  SetRobotTarget(X_WB, q);  // checks
  X_WB_from_ = X_WB_to_;
  std::copy(q_to_.begin(), q_to_.end(), q_from_.begin());
  for (int g = 0; g < model_->num_grippers(); ++g) {
    held_[g] = Held{};
    held_[g].closure_from = held_[g].closure_to = Closure(g, q);
  }
  ApplyRobot(1.0);
  mj_forward(m_, data_);
}

double WorldState::Closure(int g, std::span<const double> q) const {
  const GripperSpec& spec = model_->grippers_[g].spec;
  const double range = spec.closed[0] - spec.open[0];
  if (range == 0) return 0;
  return std::clamp((q[spec.dofs[0]] - spec.open[0]) / range, 0.0, 1.0);
}

void WorldState::SetRobotTarget(const RigidTransform& X_WB, std::span<const double> q) {
  const model::RobotModel* robot = model_->robot();
  if (!robot) throw std::invalid_argument("WorldState::SetRobotTarget(): this world has no robot");
  if (static_cast<int>(q.size()) != robot->num_dofs()) {
    throw std::invalid_argument("WorldState::SetRobotTarget(): q has size " + std::to_string(q.size()) + ", expected " +
                                std::to_string(robot->num_dofs()));
  }
  if (!X_WB.matrix().allFinite()) throw std::invalid_argument("WorldState::SetRobotTarget(): the base pose is not finite");
  for (double v : q) {
    if (!std::isfinite(v)) throw std::invalid_argument("WorldState::SetRobotTarget(): q is not finite");
  }
  X_WB_from_ = X_WB_to_;
  X_WB_to_ = X_WB;
  std::copy(q_to_.begin(), q_to_.end(), q_from_.begin());
  std::copy(q.begin(), q.end(), q_to_.begin());
  for (int g = 0; g < model_->num_grippers(); ++g) {
    Held& h = held_[g];
    const double command = Closure(g, q);
    h.closure_from = h.closure_to;
    h.closure_to = command;
    if (!h.holding()) continue;
    // Opened by the margin, or all the way: fingers that stopped within the margin of open (a
    // wide rim) let go too.
    if (command < h.closure - model_->options_.release_margin || command <= 0) {
      h.release = true;  // the fingers follow the command from the next Step on
      continue;
    }
    // Held: the fingers stay where they stopped on the object.
    const GripperSpec& spec = model_->grippers_[g].spec;
    for (size_t k = 0; k < spec.dofs.size(); ++k) {
      q_to_[spec.dofs[k]] = spec.open[k] + h.closure * (spec.closed[k] - spec.open[k]);
    }
    h.closure_from = h.closure_to = h.closure;
  }
}

void WorldState::ApplyRobot(double s) {
  const model::RobotModel* robot = model_->robot();
  if (!robot) return;
  for (size_t k = 0; k < q_step_.size(); ++k) q_step_[k] = q_from_[k] + s * (q_to_[k] - q_from_[k]);
  const Eigen::Vector3d from = Planar(X_WB_from_), to = Planar(X_WB_to_);
  const double yaw = from.z() + s * std::remainder(to.z() - from.z(), 2 * M_PI);
  RigidTransform X_WB = RigidTransform::Identity();
  X_WB.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_WB.translation() = Eigen::Vector3d(from.x() + s * (to.x() - from.x()), from.y() + s * (to.y() - from.y()),
                                       X_WB_to_.translation().z());
  kinematics::ForwardKinematics(*robot, *fk_, q_step_, X_WB);
  data_->qpos[model_->base_qpos_[0]] = X_WB.translation().x();
  data_->qpos[model_->base_qpos_[1]] = X_WB.translation().y();
  data_->qpos[model_->base_qpos_[2]] = yaw;
  for (int l = 0; l < robot->num_links(); ++l) {
    const int mocap = model_->link_mocap_[l];
    if (mocap < 0) continue;
    const RigidTransform& X = fk_->X_WL(l);
    const Eigen::Quaterniond q(X.linear());
    mjtNum* pos = data_->mocap_pos + 3 * mocap;
    mjtNum* quat = data_->mocap_quat + 4 * mocap;
    pos[0] = X.translation().x();
    pos[1] = X.translation().y();
    pos[2] = X.translation().z();
    quat[0] = q.w();
    quat[1] = q.x();
    quat[2] = q.y();
    quat[3] = q.z();
  }
}

void WorldState::PlaceHeld(double dt) {
  for (int g = 0; g < model_->num_grippers(); ++g) {
    Held& h = held_[g];
    if (h.object < 0) continue;
    const RigidTransform X_WO = fk_->X_WL(model_->grippers_[g].palm_link) * h.X_PO;
    mjtNum* qvel = data_->qvel + model_->object_dof_[h.object];
    // From where it was put last (not from qpos, which the physics step has moved on since).
    const Eigen::Vector3d p0 = h.p_WO_last;
    const Eigen::Quaterniond q0 = h.q_WO_last;
    const Eigen::Vector3d p1 = X_WO.translation();
    Eigen::Quaterniond q1(X_WO.linear());
    if (q1.dot(q0) < 0) q1.coeffs() = -q1.coeffs();
    if (dt > 0) {
      // A free joint's velocity: linear in the world frame, angular in the body's own frame.
      const Eigen::Vector3d v = (p1 - p0) / dt;
      const Eigen::AngleAxisd turn(q0.conjugate() * q1);
      const Eigen::Vector3d w = turn.axis() * (turn.angle() / dt);
      for (int k = 0; k < 3; ++k) {
        h.velocity[k] = v(k);
        h.velocity[3 + k] = std::isfinite(w(k)) ? w(k) : 0.0;
      }
      for (int k = 0; k < 6; ++k) qvel[k] = h.velocity[k];
    } else {
      for (int k = 0; k < 6; ++k) qvel[k] = 0;
    }
    h.p_WO_last = p1;
    h.q_WO_last = q1;
    PutObject(h.object, p1, q1);
  }
}

void WorldState::PutObject(int o, const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  mjtNum* qpos = data_->qpos + model_->object_qpos_[o];
  for (int k = 0; k < 3; ++k) qpos[k] = p(k);
  qpos[3] = q.w();
  qpos[4] = q.x();
  qpos[5] = q.y();
  qpos[6] = q.z();
}

void WorldState::PullFurniture(double dt) {
  const SimOptions& o = model_->options_;
  mju_zero(data_->qfrc_applied, m_->nv);
  for (int g = 0; g < model_->num_grippers(); ++g) {
    Held& h = held_[g];
    if (h.furniture_link < 0) continue;
    // A spring-damper from the grasped point Q of the part to where the fingers hold it.
    const Eigen::Vector3d target = fk_->X_WL(model_->grippers_[g].palm_link) * h.p_PQ;
    const Eigen::Vector3d p = BodyPose(data_, h.furniture_body) * h.p_FQ;
    const Eigen::Vector3d v_target = (target - h.p_WQ_target_last) / dt, v = (p - h.p_WQ_last) / dt;
    h.p_WQ_target_last = target;
    h.p_WQ_last = p;
    if ((target - p).norm() > o.furniture_grip_slip) {  // pulled past what the part allows: it slips out
      h.release = true;
      continue;
    }
    Eigen::Vector3d f = o.furniture_grip_stiffness * (target - p) + o.furniture_grip_damping * (v_target - v);
    if (f.norm() > o.furniture_grip_max_force) f *= o.furniture_grip_max_force / f.norm();
    const mjtNum force[3] = {f.x(), f.y(), f.z()}, torque[3] = {0, 0, 0}, point[3] = {p.x(), p.y(), p.z()};
    mj_applyFT(m_, data_, force, torque, point, h.furniture_body, data_->qfrc_applied);
  }
}

void WorldState::DetectGrasps(double s) {
  for (int g = 0; g < model_->num_grippers(); ++g) {
    Held& h = held_[g];
    if (h.holding() || h.closure_to <= h.closure_from) continue;  // only a closing gripper grasps
    // Which body each finger touches: an object nobody holds, or a moving furniture part.
    std::fill(finger_touch_.begin(), finger_touch_.end(), -1);
    int body = -1;
    const mjtNum* p_WQ = nullptr;
    const int palm = model_->grippers_[g].palm_slot;
    for (int c = 0; c < data_->ncon && body < 0; ++c) {
      const mjContact& con = data_->contact[c];
      int b1 = m_->geom_bodyid[con.geom1], b2 = m_->geom_bodyid[con.geom2];
      // MuJoCo's normal points from geom1 to geom2: into the object when the gripper is geom1.
      double into = 1.0;
      if (model_->body_gripper_[b1] != g) {
        std::swap(b1, b2);
        into = -1.0;
      }
      if (model_->body_gripper_[b1] != g) continue;
      const int o = model_->body_object_[b2];
      if (o >= 0 ? holder(o) >= 0 : model_->body_part_[b2] < 0) continue;
      const int finger = model_->body_finger_[b1];
      finger_touch_[finger] = b2;
      finger_push_[finger] = into * Eigen::Vector3d(con.frame[0], con.frame[1], con.frame[2]);
      for (int f = 0; f < static_cast<int>(finger_touch_.size()); ++f) {
        if (f == finger || finger_touch_[f] != b2) continue;
        // A hand: the palm and a finger squeezing it, more than 90° apart (with the robot's
        // friction of 1, each push then lies in the other's friction cone).
        if (palm >= 0 && ((f != palm && finger != palm) || finger_push_[f].dot(finger_push_[finger]) >= 0)) continue;
        body = b2;
        p_WQ = con.pos;
      }
    }
    if (body < 0) continue;
    const int object = model_->body_object_[body];
    // The fingers stop here: the gripper's joints hold their present positions.
    h.object = object;
    h.closure = h.closure_from + s * (h.closure_to - h.closure_from);
    h.closure_from = h.closure_to = h.closure;
    for (int dof : model_->grippers_[g].spec.dofs) q_from_[dof] = q_to_[dof] = q_step_[dof];
    // Held at the relative pose of this moment (the contacts' and the placement's).
    const RigidTransform X_WP = fk_->X_WL(model_->grippers_[g].palm_link);
    Event e{EventType::kGraspBegin, data_->time};
    e.gripper = g;
    if (object >= 0) {
      h.object = object;
      const RigidTransform X_WO = BodyPose(data_, body);
      h.X_PO = X_WP.inverse() * X_WO;
      h.p_WO_last = X_WO.translation();
      h.q_WO_last = Eigen::Quaterniond(X_WO.linear());
      std::fill(std::begin(h.velocity), std::end(h.velocity), 0.0);
      released_height_[object] = kNaN;
      on_floor_[object] = false;
      e.object = object;
    } else {
      h.object = -1;
      h.furniture_body = body;
      h.furniture_link = model_->body_furniture_link_[body];
      const Eigen::Vector3d p(p_WQ[0], p_WQ[1], p_WQ[2]);
      h.p_PQ = X_WP.inverse() * p;
      h.p_FQ = BodyPose(data_, body).inverse() * p;
      h.p_WQ_target_last = h.p_WQ_last = p;
      e.furniture_link = h.furniture_link;
    }
    events_.push_back(e);
  }
}

void WorldState::Release(int g) {
  Held& h = held_[g];
  Event e{EventType::kGraspEnd, data_->time};
  e.gripper = g;
  if (h.furniture_link >= 0) {
    e.furniture_link = h.furniture_link;
    events_.push_back(e);
    h = Held{};
    h.closure_from = h.closure_to = Closure(g, q_to_);
    return;
  }
  const int o = h.object;
  const int body = model_->object_body_[o];
  // The kinematic hand may have pressed the object into a surface; physics would throw it out.
  // Move it out along the deepest contact with anything but the robot first.
  double deepest = 0;
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    const int b1 = m_->geom_bodyid[con.geom1], b2 = m_->geom_bodyid[con.geom2];
    if (b1 != body && b2 != body) continue;
    const int other = b1 == body ? b2 : b1;
    if (model_->body_robot_link_[other] >= 0 || -con.dist <= deepest) continue;
    deepest = -con.dist;
    // The normal (frame's first axis) points from geom1 to geom2.
    const Eigen::Vector3d n(con.frame[0], con.frame[1], con.frame[2]);
    out = b1 == body ? -n : n;
  }
  mjtNum* qpos = data_->qpos + model_->object_qpos_[o];
  for (int k = 0; k < 3; ++k) qpos[k] += deepest * out(k);
  mjtNum* qvel = data_->qvel + model_->object_dof_[o];
  for (int k = 0; k < 6; ++k) qvel[k] = deepest > 0 ? 0.0 : h.velocity[k];
  released_height_[o] = qpos[2];
  e.object = o;
  events_.push_back(e);
  h = Held{};
  h.closure_from = h.closure_to = Closure(g, q_to_);
}

void WorldState::CapSpeeds() {
  const double cap = model_->options_.max_object_speed;
  if (!(cap > 0)) return;
  for (int o = 0; o < model_->num_objects(); ++o) {
    // The speed of its centre of mass (as ObjectSpeed), from the free joint's velocity: linear at
    // the body's origin in the world frame, angular in the body's frame. Both scaled alike.
    mjtNum* v = data_->qvel + model_->object_dof_[o];
    const int b = model_->object_body_[o];
    mjtNum w[3], r[3], wxr[3], c[3];
    mju_rotVecMat(w, v + 3, data_->xmat + 9 * b);
    mju_sub3(r, data_->xipos + 3 * b, data_->xpos + 3 * b);
    mju_cross(wxr, w, r);
    mju_add3(c, v, wxr);
    const double speed = mju_norm3(c);
    if (speed > cap) mju_scl(v, v, cap / speed, 6);
  }
}

void WorldState::StopBodies(bool held_too) {
  for (int o = 0; o < model_->num_objects(); ++o) {
    if (held_too || holder(o) < 0) mju_zero(data_->qvel + model_->object_dof_[o], 6);
  }
  for (int b = 1; b < m_->nbody; ++b) {
    if (model_->body_part_[b] == b) mju_zero(data_->qvel + m_->body_dofadr[b], m_->body_dofnum[b]);
  }
}

void WorldState::KeepGoodState() {
  good_qpos_.assign(data_->qpos, data_->qpos + m_->nq);
  good_qvel_.assign(data_->qvel, data_->qvel + m_->nv);
}

void WorldState::RecoverStep(double time_before, double s) {
  // mj_step checks the state at its start and, finding a bad position, velocity or acceleration,
  // resets the data to the model's start (its clock too: that is how it shows here). A step can
  // also leave bad numbers that only the next one would find. Either way: the world as it was
  // after the last good step, every object at rest, the clock on.
  auto bad = [](const mjtNum* x, int n) {
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(x[i]) || std::abs(x[i]) > 1e9) return true;
    }
    return false;
  };
  if (data_->time > time_before + 0.5 * m_->opt.timestep && !bad(data_->qpos, m_->nq) && !bad(data_->qvel, m_->nv)) {
    KeepGoodState();
    return;
  }
  int fastest = -1;
  double top = 0;
  for (int o = 0; o < model_->num_objects(); ++o) {
    const double speed = mju_norm3(good_qvel_.data() + model_->object_dof_[o]);
    if (speed > top) top = speed, fastest = o;
  }
  std::copy(good_qpos_.begin(), good_qpos_.end(), data_->qpos);
  std::copy(good_qvel_.begin(), good_qvel_.end(), data_->qvel);
  StopBodies(true);
  data_->time = time_before + m_->opt.timestep;
  ApplyRobot(s);
  mj_forward(m_, data_);
  Event e{EventType::kPhysicsRecovered, data_->time};
  e.object = fastest;
  e.value = top;
  events_.push_back(e);
}

int WorldState::holder(int i) const {
  for (size_t g = 0; g < held_.size(); ++g) {
    if (held_[g].object == i) return static_cast<int>(g);
  }
  return -1;
}

void WorldState::Step(double seconds) {
  events_.clear();
  part_contacts_.clear();
  for (int g = 0; g < model_->num_grippers(); ++g) {
    if (held_[g].release) Release(g);  // SetRobotTarget already gave the fingers the command
  }
  const bool pulling = std::any_of(held_.begin(), held_.end(), [](const Held& h) { return h.furniture_link >= 0; });
  if (pulling || pulled_) mju_zero(data_->qfrc_applied, m_->nv);
  pulled_ = pulling;
  const int steps = std::max(1, static_cast<int>(std::lround(seconds / m_->opt.timestep)));
  const double dt = m_->opt.timestep;
  const bool robot = model_->robot() != nullptr;
  steps_ += steps;
  const bool asleep = robot && model_->options_.sleep && NothingCanHappen();
  std::copy(data_->qvel, data_->qvel + m_->nv, tick_qvel_.begin());  // this tick's start, for the next one's
  tick_seconds_ = seconds;
  if (asleep) {
    slept_steps_ += steps;
    for (int i = 0; i < steps; ++i) data_->time += dt;  // as mj_step adds it
    StopBodies(false);  // bodies asleep do not creep
    // What the robot holds is where its palm is now, at the tick's mean velocity.
    PlaceHeld(seconds);
  }
  for (int i = 0; i < steps && !asleep; ++i) {
    const double s = static_cast<double>(i + 1) / steps;
    if (robot) {
      // Kinematic robot: where the command says, the base at the command's velocity (the rest are
      // mocap bodies); what it holds goes with it.
      ApplyRobot(s);
      const Eigen::Vector3d from = Planar(X_WB_from_), to = Planar(X_WB_to_);
      data_->qvel[model_->base_dof_[0]] = (to.x() - from.x()) / seconds;
      data_->qvel[model_->base_dof_[1]] = (to.y() - from.y()) / seconds;
      data_->qvel[model_->base_dof_[2]] = std::remainder(to.z() - from.z(), 2 * M_PI) / seconds;
      if (std::any_of(held_.begin(), held_.end(), [](const Held& h) { return h.holding(); })) {
        PlaceHeld(dt);
        PullFurniture(dt);
      }
    }
    const double time_before = data_->time;
    if (i == 0) KeepGoodState();  // what the tick starts from (moved while asleep, placed, reset)
    mj_step(m_, data_);
    CapSpeeds();
    RecoverStep(time_before, s);
    if (robot) {
      DetectGrasps(s);
      if (i + 1 < steps) PartContacts(part_contacts_);  // (the last step's are the tick's own)
    }
  }
  for (int w = 0; w < mjNWARNING && w < 8; ++w) {
    if (data_->warning[w].number > 0 && warning_time_[w] < 0) warning_time_[w] = data_->time;
  }
  if (robot) {  // hold the reached pose until the next target
    X_WB_from_ = X_WB_to_;
    q_from_ = q_to_;
    ApplyRobot(1.0);
    for (int k = 0; k < 3; ++k) data_->qvel[model_->base_dof_[k]] = 0;
    if (std::any_of(held_.begin(), held_.end(), [](const Held& h) { return h.object >= 0; })) PlaceHeld(0);
    if (asleep) {  // where everything is and what touches what; the dynamics did not change
      mj_kinematics(m_, data_);
      mj_comPos(m_, data_);
      mj_comVel(m_, data_);
      mj_collision(m_, data_);
    } else {
      mj_forward(m_, data_);
    }
  }
  UpdateEvents();
}

bool WorldState::NothingCanHappen() {
  for (const Held& h : held_) {
    if (h.furniture_link >= 0 || h.release) return false;
  }
  // Everything that moves by physics is at rest: the objects nobody holds and the furniture's
  // moving parts. Along a slide, also not accelerating at the last physics step (an object at
  // the top of a bounce is still falling). About an axis, not accelerating on the tick's
  // average: a light object resting in contact (a spoon: 40 g, 9e-5 kg m^2) has the solver's
  // angular accelerations of up to 0.5 rad/s^2 at every step while it turns less than 2e-3
  // rad/s, and taking those for motion kept the physics awake for a third of a trial.
  constexpr double kSpeed = 5e-4, kTurn = 5e-3;        // m/s, rad/s
  constexpr double kAcceleration = 0.05, kTurnAcceleration = 0.5;  // m/s^2, rad/s^2 (10 cm from the axis: 0.05 m/s^2)
  auto resting = [&](int dof, int n, bool first_turns) {
    for (int k = 0; k < n; ++k) {
      const int d = dof + k;
      const bool turn = n == 6 ? k >= 3 : first_turns;
      if (std::abs(data_->qvel[d]) > (turn ? kTurn : kSpeed)) return false;
      // (After a Reset there is no last tick: the last step's acceleration, a body left in the air falling.)
      const double a = turn && tick_seconds_ > 0 ? (data_->qvel[d] - tick_qvel_[d]) / tick_seconds_ : data_->qacc[d];
      if (std::abs(a) > (turn ? kTurnAcceleration : kAcceleration)) return false;
    }
    return true;
  };
  for (int o = 0; o < model_->num_objects(); ++o) {
    if (holder(o) < 0 && !resting(model_->object_dof_[o], 6, false)) return false;
  }
  for (int b = 1; b < m_->nbody; ++b) {
    if (model_->body_part_[b] != b) continue;
    for (int j = m_->body_jntadr[b]; j < m_->body_jntadr[b] + m_->body_jntnum[b]; ++j) {
      if (!resting(m_->jnt_dofadr[j], 1, m_->jnt_type[j] == mjJNT_HINGE)) return false;
    }
  }
  // The robot and what it holds, swept from where the last tick left them (the state is
  // forward'ed) to this tick's target, must stay clear of every body at rest by the margin, and
  // what it holds clear of the furniture too. A robot link that does not move in this tick
  // cannot start anything with a body at rest, however close (the base standing at a drawer
  // front while the arm works above: in the IAI kitchen, another fifth of a trial awake). Where
  // the bounding boxes come that close, MuJoCo's own narrow phase decides, with the margin grown
  // by how far any point of the mover went in this tick (a box turned 45 degrees, as an arm's
  // links are, fills half of its bounding box).
  auto held = [&](int g) {
    const int o = model_->body_object_[m_->geom_bodyid[g]];
    return o >= 0 && holder(o) >= 0;
  };
  auto add = [&](std::vector<Box>& to, int g) {
    Box& box = to.emplace_back();
    box.geom = g;
    GeomBox(m_, data_, g, box.lo, box.hi);
    box.p = Eigen::Map<const Eigen::Vector3d>(data_->geom_xpos + 3 * g);
    box.R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(data_->geom_xmat + 9 * g);
  };
  movers_.clear();
  resting_.clear();
  for (int g : model_->mover_geoms_) add(movers_, g);
  for (const Held& h : held_) {
    if (h.object < 0) continue;
    for (int g : model_->object_geoms_[h.object]) add(movers_, g);
  }
  for (int g : model_->physics_geoms_) {
    if (!held(g)) add(resting_, g);
  }
  ApplyRobot(1.0);
  for (int g = 0; g < model_->num_grippers(); ++g) {  // held objects at the target (the steps redo it if awake)
    const Held& h = held_[g];
    if (h.object < 0) continue;
    const RigidTransform X_WO = fk_->X_WL(model_->grippers_[g].palm_link) * h.X_PO;
    PutObject(h.object, X_WO.translation(), Eigen::Quaterniond(X_WO.linear()));
  }
  mj_kinematics(m_, data_);
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(model_->options_.sleep_margin);
  auto overlap = [](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& klo,
                    const Eigen::Vector3d& khi) { return (lo.array() <= khi.array()).all() && (hi.array() >= klo.array()).all(); };
  mjContact* buffer = reinterpret_cast<mjContact*>(narrow_.data());
  auto within = [&](int g1, int g2, double distance) {  // a contact closer than that (or no function to tell)
    double depth;
    return NarrowPhase(m_, data_, g1, g2, distance, buffer, depth) != 0;
  };
  for (const Box& mover : movers_) {
    const int g = mover.geom;
    Eigen::Vector3d lo, hi;
    GeomBox(m_, data_, g, lo, hi);
    const bool still = model_->geom_robot_link_[g] >= 0 && lo == mover.lo && hi == mover.hi;
    const Eigen::Map<const Eigen::Vector3d> p(data_->geom_xpos + 3 * g);
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(data_->geom_xmat + 9 * g);
    const double swept = (p - mover.p).norm() + Eigen::AngleAxisd(mover.R.transpose() * R).angle() * m_->geom_rbound[g];
    const double reach = model_->options_.sleep_margin + swept;
    lo = lo.cwiseMin(mover.lo) - margin;
    hi = hi.cwiseMax(mover.hi) + margin;
    if (!still) {
      for (const Box& r : resting_) {
        if (overlap(lo, hi, r.lo, r.hi) && CanCollide(m_, g, r.geom) && within(g, r.geom, reach)) return false;
      }
    }
    if (model_->geom_robot_link_[g] >= 0) continue;  // the robot against the furniture: no physics (StaticContacts)
    for (const SimModel::StaticGeom& sg : model_->static_geoms_) {
      if (!CanCollide(m_, g, sg.geom)) continue;
      if (m_->geom_type[sg.geom] == mjGEOM_PLANE) {  // the box reaches below its surface
        const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(data_->geom_xmat + 9 * sg.geom);
        const Eigen::Vector3d n = R.col(2), c = (lo + hi) / 2, e = (hi - lo) / 2;
        const Eigen::Map<const Eigen::Vector3d> p(data_->geom_xpos + 3 * sg.geom);
        if (n.dot(c - p) - n.cwiseAbs().dot(e) <= 0) return false;
      } else if (overlap(lo, hi, sg.lo, sg.hi) && within(g, sg.geom, reach)) {
        return false;
      }
    }
  }
  return true;
}

void WorldState::UpdateEvents() {
  const double t = data_->time;
  // Robot-furniture collisions: edges of the set of touching (robot link, furniture link) pairs.
  std::swap(previous_contacts_, contacts_);
  StaticContacts();
  auto same = [](const RobotContact& a, const RobotContact& b) {
    return a.robot_link == b.robot_link && a.furniture_link == b.furniture_link;
  };
  for (const RobotContact& c : contacts_) {
    if (std::none_of(previous_contacts_.begin(), previous_contacts_.end(), [&](const RobotContact& p) { return same(p, c); })) {
      Event e{EventType::kCollisionBegin, t, c.robot_link, c.furniture_link};
      e.value = c.depth;
      events_.push_back(e);
    }
  }
  for (const RobotContact& p : previous_contacts_) {
    if (std::none_of(contacts_.begin(), contacts_.end(), [&](const RobotContact& c) { return same(p, c); })) {
      Event e{EventType::kCollisionEnd, t, p.robot_link, p.furniture_link};
      e.value = p.depth;
      events_.push_back(e);
    }
  }
  // Supports: an object that is not held, touching something below it (contact normal mostly
  // vertical, the other body underneath), rests on it. The floor is any world geometry touched
  // below SimOptions::floor_height.
  seen_.clear();
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    const int b1 = m_->geom_bodyid[con.geom1], b2 = m_->geom_bodyid[con.geom2];
    for (int side = 0; side < 2; ++side) {  // each object in the contact, held up by the other body
      const int ob = side == 0 ? b1 : b2, other = side == 0 ? b2 : b1;
      const int o = model_->body_object_[ob];
      if (o < 0 || holder(o) >= 0) continue;
      const int furniture = model_->body_furniture_link_[other];
      if (furniture >= 0 && con.pos[2] < model_->options_.floor_height && !on_floor_[o]) {
        on_floor_[o] = true;
        Event e{EventType::kFellToFloor, t};
        e.object = o;
        e.furniture_link = furniture;
        events_.push_back(e);
      }
      // The frame's first axis is the normal, pointing from geom1 to geom2.
      const double nz = con.frame[2] * (side == 0 ? -1.0 : 1.0);  // normal pointing up into the object
      if (nz < 0.7) continue;
      const Support s{o, furniture, model_->body_object_[other], t};
      if (s.furniture_link < 0 && s.on_object < 0) continue;  // held up by the robot, not supported
      if (std::find(seen_.begin(), seen_.end(), s) == seen_.end()) seen_.push_back(s);
    }
  }
  // Supports begin at once and end when gone for support_debounce (at once when picked up).
  for (const Support& s : seen_) {
    auto it = std::find(supports_.begin(), supports_.end(), s);
    if (it != supports_.end()) {
      it->last_seen = t;
      continue;
    }
    supports_.push_back(s);
    Event e{EventType::kSupportBegin, t, -1, s.furniture_link};
    e.object = s.object;
    e.on_object = s.on_object;
    events_.push_back(e);
  }
  for (size_t k = 0; k < supports_.size();) {
    const Support& s = supports_[k];
    if (s.last_seen == t || (t - s.last_seen < model_->options_.support_debounce && holder(s.object) < 0)) {
      ++k;
      continue;
    }
    Event e{EventType::kSupportEnd, t, -1, s.furniture_link};
    e.object = s.object;
    e.on_object = s.on_object;
    events_.push_back(e);
    supports_.erase(supports_.begin() + k);
  }
  // A released object that lands: dropped if it fell far.
  for (int o = 0; o < model_->num_objects(); ++o) {
    if (std::isnan(released_height_[o]) || (support(o).first < 0 && support(o).second < 0 && !on_floor_[o])) continue;
    const double fall = released_height_[o] - data_->qpos[model_->object_qpos_[o] + 2];
    released_height_[o] = kNaN;
    if (fall > model_->options_.drop_height) {
      Event e{EventType::kDropped, t};
      e.object = o;
      e.value = fall;
      events_.push_back(e);
    }
  }
}

std::pair<int, int> WorldState::support(int i) const {
  for (const Support& s : supports_) {
    if (s.object == i) return {s.furniture_link, s.on_object};
  }
  return {-1, -1};
}

void WorldState::RobotFurnitureContacts(std::vector<RobotContact>& out) const {
  out.assign(contacts_.begin(), contacts_.end());
}

namespace {

void AddContact(std::vector<RobotContact>& out, int robot_link, int furniture_link, double depth) {
  auto it = std::find_if(out.begin(), out.end(), [&](const RobotContact& r) {
    return r.robot_link == robot_link && r.furniture_link == furniture_link;
  });
  if (it == out.end()) {
    out.push_back({robot_link, furniture_link, depth});
  } else {
    it->depth = std::max(it->depth, depth);
  }
}

}  // namespace

void WorldState::PartContacts(std::vector<RobotContact>& out) const {
  if (!model_->robot()) return;
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    const int b1 = m_->geom_bodyid[con.geom1], b2 = m_->geom_bodyid[con.geom2];
    int robot_link = model_->geom_robot_link_[con.geom1], furniture_body = b2;
    if (robot_link < 0) {
      robot_link = model_->geom_robot_link_[con.geom2];
      furniture_body = b1;
    }
    const int furniture_link = model_->body_furniture_link_[furniture_body];
    if (robot_link < 0 || furniture_link < 0) continue;
    // A gripper touching the furniture part it holds (the handle and the drawer it is fixed
    // to) is not a collision.
    const int g = std::max(model_->body_gripper_[b1], model_->body_gripper_[b2]);
    if (g >= 0 && held_[g].furniture_body >= 0 &&
        model_->body_part_[held_[g].furniture_body] == model_->body_part_[furniture_body]) {
      continue;
    }
    AddContact(out, robot_link, furniture_link, -con.dist);
  }
}

void WorldState::StaticContacts() {
  contacts_.clear();
  if (!model_->robot()) return;
  // Against the furniture's moving parts (drawers, doors): MuJoCo's own contacts, now and at any
  // physics step of the tick (a base that knocks the drawer's handle for two steps did move it).
  contacts_.assign(part_contacts_.begin(), part_contacts_.end());
  PartContacts(contacts_);
  // Against static furniture, which MuJoCo does not collide with mocap bodies: bounding boxes,
  // then MuJoCo's own narrow phase for the pairs that overlap.
  mjContact* buffer = reinterpret_cast<mjContact*>(narrow_.data());
  for (int rg : model_->robot_geoms_) {
    Eigen::Vector3d lo, hi;
    GeomBox(m_, data_, rg, lo, hi);
    const int robot_link = model_->geom_robot_link_[rg];
    for (const SimModel::StaticGeom& sg : model_->static_geoms_) {
      if ((lo.array() > sg.hi.array()).any() || (hi.array() < sg.lo.array()).any()) continue;
      if (!CanCollide(m_, rg, sg.geom)) continue;
      double depth;
      if (NarrowPhase(m_, data_, rg, sg.geom, 0.0, buffer, depth) > 0 && depth > 0) AddContact(contacts_, robot_link, model_->body_furniture_link_[m_->geom_bodyid[sg.geom]], depth);
    }
  }
}

WorldState::Grip WorldState::GripOf(int g) const {
  const Held& h = held_.at(g);
  Grip grip;
  grip.closure = h.holding() ? h.closure : h.closure_to;
  const int held_body = h.object >= 0 ? model_->object_body_[h.object] : h.furniture_body;
  if (held_body < 0) return grip;
  unsigned touching = 0;  // bit per finger
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    int b1 = m_->geom_bodyid[con.geom1], b2 = m_->geom_bodyid[con.geom2];
    if (model_->body_gripper_[b1] != g) std::swap(b1, b2);
    if (model_->body_gripper_[b1] != g || b2 != held_body) continue;
    touching |= 1u << std::min(model_->body_finger_[b1], 31);
    grip.depth = std::max(grip.depth, -con.dist);
  }
  grip.fingers_touching = __builtin_popcount(touching);
  return grip;
}

std::vector<std::string> WorldState::Warnings() const {
  static const char* const kWhat[] = {"(near) singular inertia", "too many contacts (MjcfOptions::max_contacts)",
                                      "too many constraints (MjcfOptions::max_constraints)", "too many visual geoms",
                                      "bad number in qpos", "bad number in qvel", "bad number in qacc (the step was "
                                      "undone: physics_recovered)", "bad number in ctrl"};
  std::vector<std::string> out;
  for (int w = 0; w < mjNWARNING && w < 8; ++w) {
    if (data_->warning[w].number <= 0) continue;
    char time[32];
    std::snprintf(time, sizeof time, "%.3f", std::max(0.0, warning_time_[w]));
    out.push_back(std::string(kWhat[w]) + ": " + std::to_string(data_->warning[w].number) + " times since " + time + " s");
  }
  return out;
}

double WorldState::time() const { return data_->time; }

RigidTransform WorldState::RobotLinkPose(int l) const {
  // The root is the base body, the links with geometry mocap bodies; the others are where our
  // forward kinematics put them for the last physics step (the same pose: the mocap bodies are
  // placed from it).
  const int b = model_->link_body_.at(l);
  if (b >= 0) return BodyPose(data_, b);
  return fk_->X_WL(l);
}

RigidTransform WorldState::ObjectPose(int i) const { return BodyPose(data_, model_->object_body_.at(i)); }

double WorldState::ObjectSpeed(int i) const {
  const int b = model_->object_body_.at(i);
  // cvel: (angular; linear) at the subtree centre of mass, in world orientation.
  const mjtNum* v = data_->cvel + 6 * b;
  return std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
}

void WorldState::FurnitureConfiguration(std::vector<double>& q) const {
  q.resize(model_->furniture_dof_qpos_.size());
  for (size_t i = 0; i < q.size(); ++i) {
    const int a = model_->furniture_dof_qpos_[i];
    q[i] = a >= 0 ? data_->qpos[a] : 0.0;
  }
}

double WorldState::JointPosition(const std::string& joint) const {
  const int j = mj_name2id(m_, mjOBJ_JOINT, (model_->furniture_prefix_ + joint).c_str());
  if (j < 0) return kNaN;
  return data_->qpos[m_->jnt_qposadr[j]];
}

}  // namespace deimos::sim
