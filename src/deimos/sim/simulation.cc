#include "deimos/sim/simulation.h"

#include <mujoco/mujoco.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <filesystem>
#include <fstream>

namespace deimos::sim {

namespace {

// (x, y, yaw) of a base pose.
Eigen::Vector3d Planar(const RigidTransform& X) {
  return {X.translation().x(), X.translation().y(), std::atan2(X.linear()(1, 0), X.linear()(0, 0))};
}

}  // namespace

Result<std::unique_ptr<Simulation>> Simulation::Create(const WorldModel& world, const MjcfOptions& options) {
  return Create(world, nullptr, options);
}

Result<std::unique_ptr<Simulation>> Simulation::Create(const WorldModel& world,
                                                       std::shared_ptr<const model::RobotModel> robot,
                                                       const MjcfOptions& options) {
  auto mjcf = GenerateMjcf(world, options, robot.get());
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
  char error[1024] = "";
  mjModel* m = mj_loadXML(file.c_str(), nullptr, error, sizeof error);
  std::filesystem::remove(file);
  if (!m) return InvalidInput(world.source.string() + ": MuJoCo rejected the generated model: " + error);
  auto sim = std::unique_ptr<Simulation>(new Simulation());
  sim->model_ = m;
  sim->data_ = mj_makeData(m);
  sim->mjcf_ = std::move(mjcf).value();
  sim->furniture_ = world.furniture;
  sim->furniture_prefix_ = world.furniture->name() + "/";
  sim->body_object_.assign(m->nbody, -1);
  for (const WorldObject& o : world.objects) {
    sim->object_body_.push_back(mj_name2id(m, mjOBJ_BODY, o.name.c_str()));
    sim->body_object_[sim->object_body_.back()] = sim->num_objects() - 1;
  }
  sim->body_robot_link_.assign(m->nbody, -1);
  sim->body_furniture_link_.assign(m->nbody, -1);
  for (int l = 0; l < world.furniture->num_links(); ++l) {
    const int b = mj_name2id(m, mjOBJ_BODY, (sim->furniture_prefix_ + world.furniture->link(l).name).c_str());
    if (b >= 0) sim->body_furniture_link_[b] = l;
  }
  if (robot) {
    sim->robot_ = robot;
    sim->fk_ = std::make_unique<kinematics::KinematicsData>(*robot);
    const int base = mj_name2id(m, mjOBJ_BODY, "robot/base");
    sim->body_robot_link_[base] = robot->root_link();
    for (int k = 0; k < 3; ++k) {
      const char* names[] = {"robot/base_x", "robot/base_y", "robot/base_yaw"};
      const int id = mj_name2id(m, mjOBJ_JOINT, names[k]);
      sim->base_qpos_[k] = m->jnt_qposadr[id];
      sim->base_dof_[k] = m->jnt_dofadr[id];
    }
    for (int l = 0; l < robot->num_links(); ++l) {
      const int b = mj_name2id(m, mjOBJ_BODY, ("robot/" + robot->link(l).name).c_str());
      if (b >= 0) sim->body_robot_link_[b] = l;
    }
    for (int j = 0; j < robot->num_joints(); ++j) {
      if (robot->joint(j).type == model::JointType::kFixed) continue;
      const int id = mj_name2id(m, mjOBJ_JOINT, ("robot/" + robot->joint(j).name).c_str());
      if (id >= 0) sim->robot_joints_.push_back({j, m->jnt_qposadr[id], m->jnt_dofadr[id]});
    }
    sim->X_WB_from_ = sim->X_WB_to_ = world.X_WB_start;
    sim->joint_from_.assign(sim->robot_joints_.size(), 0.0);
    sim->joint_to_ = sim->joint_from_;
    sim->SetRobotTarget(world.X_WB_start, robot->ZeroConfiguration());
    sim->joint_from_ = sim->joint_to_;
    sim->ApplyRobot(1.0);
  }
  mj_forward(m, sim->data_);
  return sim;
}

void Simulation::SetRobotTarget(const RigidTransform& X_WB, std::span<const double> q) {
  if (!robot_) throw std::invalid_argument("Simulation::SetRobotTarget(): this simulation has no robot");
  if (static_cast<int>(q.size()) != robot_->num_dofs()) {
    throw std::invalid_argument("Simulation::SetRobotTarget(): q has size " + std::to_string(q.size()) + ", expected " +
                                std::to_string(robot_->num_dofs()));
  }
  if (!X_WB.matrix().allFinite()) throw std::invalid_argument("Simulation::SetRobotTarget(): the base pose is not finite");
  for (double v : q) {
    if (!std::isfinite(v)) throw std::invalid_argument("Simulation::SetRobotTarget(): q is not finite");
  }
  X_WB_from_ = X_WB_to_;
  X_WB_to_ = X_WB;
  kinematics::ForwardKinematics(*robot_, *fk_, q);  // for the mimic joints' positions
  for (size_t k = 0; k < robot_joints_.size(); ++k) {
    joint_from_[k] = joint_to_[k];
    joint_to_[k] = fk_->joint_positions()[robot_joints_[k].model_joint];
  }
}

void Simulation::ApplyRobot(double s) {
  if (!robot_) return;
  const Eigen::Vector3d from = Planar(X_WB_from_), to = Planar(X_WB_to_);
  const Eigen::Vector3d delta(to.x() - from.x(), to.y() - from.y(), std::remainder(to.z() - from.z(), 2 * M_PI));
  for (int k = 0; k < 3; ++k) data_->qpos[base_qpos_[k]] = from(k) + s * delta(k);
  for (size_t k = 0; k < robot_joints_.size(); ++k) {
    data_->qpos[robot_joints_[k].qpos] = joint_from_[k] + s * (joint_to_[k] - joint_from_[k]);
  }
}

Simulation::~Simulation() {
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

void Simulation::Step(double seconds) {
  const int steps = std::max(1, static_cast<int>(std::lround(seconds / model_->opt.timestep)));
  for (int i = 0; i < steps; ++i) {
    if (robot_) {
      // Kinematic robot: where the command says, at the command's velocity.
      ApplyRobot(static_cast<double>(i + 1) / steps);
      for (size_t k = 0; k < robot_joints_.size(); ++k) {
        data_->qvel[robot_joints_[k].dof] = (joint_to_[k] - joint_from_[k]) / seconds;
      }
      const Eigen::Vector3d from = Planar(X_WB_from_), to = Planar(X_WB_to_);
      const double dyaw = std::remainder(to.z() - from.z(), 2 * M_PI);
      data_->qvel[base_dof_[0]] = (to.x() - from.x()) / seconds;
      data_->qvel[base_dof_[1]] = (to.y() - from.y()) / seconds;
      data_->qvel[base_dof_[2]] = dyaw / seconds;
    }
    mj_step(model_, data_);
  }
  if (robot_) {  // hold the reached pose until the next target
    X_WB_from_ = X_WB_to_;
    joint_from_ = joint_to_;
    ApplyRobot(1.0);
    for (const RobotJoint& j : robot_joints_) data_->qvel[j.dof] = 0;
    for (int k = 0; k < 3; ++k) data_->qvel[base_dof_[k]] = 0;
    mj_forward(model_, data_);
  }
  UpdateEvents();
}

std::string_view Simulation::ToString(EventType type) {
  switch (type) {
    case EventType::kCollisionBegin: return "collision_begin";
    case EventType::kCollisionEnd: return "collision_end";
    case EventType::kSupportBegin: return "support_begin";
    case EventType::kSupportEnd: return "support_end";
  }
  return "unknown";
}

void Simulation::UpdateEvents() {
  events_.clear();
  const double t = data_->time;
  // Robot-furniture collisions: edges of the set of touching (robot link, furniture link) pairs.
  std::swap(previous_contacts_, contacts_);
  RobotFurnitureContacts(contacts_);
  auto same = [](const RobotContact& a, const RobotContact& b) {
    return a.robot_link == b.robot_link && a.furniture_link == b.furniture_link;
  };
  for (const RobotContact& c : contacts_) {
    if (std::none_of(previous_contacts_.begin(), previous_contacts_.end(), [&](const RobotContact& p) { return same(p, c); })) {
      events_.push_back({EventType::kCollisionBegin, t, c.robot_link, c.furniture_link, -1, -1, c.depth});
    }
  }
  for (const RobotContact& p : previous_contacts_) {
    if (std::none_of(contacts_.begin(), contacts_.end(), [&](const RobotContact& c) { return same(p, c); })) {
      events_.push_back({EventType::kCollisionEnd, t, p.robot_link, p.furniture_link, -1, -1, p.depth});
    }
  }
  // Supports: an object touching something below it (contact normal mostly vertical, the other
  // body underneath) rests on it.
  std::swap(previous_supports_, supports_);
  supports_.clear();
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    const int b1 = model_->geom_bodyid[con.geom1], b2 = model_->geom_bodyid[con.geom2];
    for (int side = 0; side < 2; ++side) {  // each object in the contact, held up by the other body
      const int ob = side == 0 ? b1 : b2, other = side == 0 ? b2 : b1;
      const int o = body_object_[ob];
      if (o < 0) continue;
      // The frame's first axis is the normal, pointing from geom1 to geom2.
      const double nz = con.frame[2] * (side == 0 ? -1.0 : 1.0);  // normal pointing up into the object
      if (nz < 0.7) continue;
      const Support s{o, body_furniture_link_[other], body_object_[other]};
      if (s.furniture_link < 0 && s.on_object < 0) continue;  // held by the robot, not supported
      if (std::find(supports_.begin(), supports_.end(), s) == supports_.end()) supports_.push_back(s);
    }
  }
  for (const Support& s : supports_) {
    if (std::find(previous_supports_.begin(), previous_supports_.end(), s) == previous_supports_.end()) {
      events_.push_back({EventType::kSupportBegin, t, -1, s.furniture_link, s.object, s.on_object, 0});
    }
  }
  for (const Support& s : previous_supports_) {
    if (std::find(supports_.begin(), supports_.end(), s) == supports_.end()) {
      events_.push_back({EventType::kSupportEnd, t, -1, s.furniture_link, s.object, s.on_object, 0});
    }
  }
}

void Simulation::RobotFurnitureContacts(std::vector<RobotContact>& out) const {
  out.clear();
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    const int b1 = model_->geom_bodyid[con.geom1], b2 = model_->geom_bodyid[con.geom2];
    int robot_link = body_robot_link_[b1], furniture_link = body_furniture_link_[b2];
    if (robot_link < 0 || furniture_link < 0) {
      robot_link = body_robot_link_[b2];
      furniture_link = body_furniture_link_[b1];
    }
    if (robot_link < 0 || furniture_link < 0) continue;
    const double depth = -con.dist;
    auto it = std::find_if(out.begin(), out.end(), [&](const RobotContact& r) {
      return r.robot_link == robot_link && r.furniture_link == furniture_link;
    });
    if (it == out.end()) {
      out.push_back({robot_link, furniture_link, depth});
    } else {
      it->depth = std::max(it->depth, depth);
    }
  }
}

void Simulation::Reset() {
  mj_resetData(model_, data_);
  ApplyRobot(1.0);
  mj_forward(model_, data_);
  contacts_.clear();
  supports_.clear();
  events_.clear();
}

double Simulation::time() const { return data_->time; }

RigidTransform Simulation::ObjectPose(int i) const {
  const int b = object_body_.at(i);
  const mjtNum* p = data_->xpos + 3 * b;
  const mjtNum* q = data_->xquat + 4 * b;
  return MakeTransform(Eigen::Vector3d(p[0], p[1], p[2]), q[1], q[2], q[3], q[0]);
}

double Simulation::ObjectSpeed(int i) const {
  const int b = object_body_.at(i);
  // cvel: (angular; linear) at the subtree centre of mass, in world orientation.
  const mjtNum* v = data_->cvel + 6 * b;
  return std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5]);
}

double Simulation::JointPosition(const std::string& joint) const {
  const int j = mj_name2id(model_, mjOBJ_JOINT, (furniture_prefix_ + joint).c_str());
  if (j < 0) return std::nan("");
  return data_->qpos[model_->jnt_qposadr[j]];
}

}  // namespace deimos::sim
