#include "deimos/sim/collision_checker.h"
#include "deimos/sim/geom_box.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace deimos::sim {

namespace {

using internal::GeomBox;
using internal::NarrowPhase;

bool Overlap(const Eigen::Vector3d& lo1, const Eigen::Vector3d& hi1, const Eigen::Vector3d& lo2,
             const Eigen::Vector3d& hi2) {
  return !((lo1.array() > hi2.array()).any() || (hi1.array() < lo2.array()).any());
}

}  // namespace

CollisionChecker::CollisionChecker(std::shared_ptr<const SimModel> model) : model_(std::move(model)) {
  if (!model_ || !model_->robot()) throw std::invalid_argument("CollisionChecker: the simulation has no robot");
  const mjModel* m = model_->model_;
  data_ = mj_makeData(m);
  if (!data_) throw std::bad_alloc();
  fk_ = std::make_unique<kinematics::KinematicsData>(*model_->robot());
  narrow_.resize(sizeof(mjContact) * mjMAXCONPAIR);
  floor_height_ = model_->options().floor_height;
  object_geoms_.resize(model_->num_objects());
  geom_local_.resize(m->ngeom, RigidTransform::Identity());
  for (int g = 0; g < m->ngeom; ++g) {
    const mjtNum* p = m->geom_pos + 3 * g;
    const mjtNum* q = m->geom_quat + 4 * g;
    geom_local_[g] = MakeTransform(Eigen::Vector3d(p[0], p[1], p[2]), q[1], q[2], q[3], q[0]);
    const int b = m->geom_bodyid[g];
    if (model_->body_robot_link_[b] >= 0) robot_geoms_.push_back(g);
    if (model_->body_object_[b] >= 0) object_geoms_[model_->body_object_[b]].push_back(g);
  }
  obstacles_.reserve(m->ngeom);
}

CollisionChecker::~CollisionChecker() {
  if (data_) mj_deleteData(data_);
}

void CollisionChecker::Update(const WorldState& world) {
  if (&world.model() != model_.get()) throw std::invalid_argument("CollisionChecker::Update(): a world of another model");
  const mjModel* m = model_->model_;
  std::copy(world.data_->qpos, world.data_->qpos + m->nq, data_->qpos);
  std::copy(world.data_->mocap_pos, world.data_->mocap_pos + 3 * m->nmocap, data_->mocap_pos);
  std::copy(world.data_->mocap_quat, world.data_->mocap_quat + 4 * m->nmocap, data_->mocap_quat);
  mj_kinematics(m, data_);
  obstacles_.clear();
  for (int g = 0; g < m->ngeom; ++g) {
    const int b = m->geom_bodyid[g];
    const int furniture = model_->body_furniture_link_[b], object = model_->body_object_[b];
    if (furniture < 0 && object < 0) continue;
    if (m->geom_type[g] == mjGEOM_PLANE) continue;  // the floor
    Obstacle o{g, furniture, object, {}, {}};
    GeomBox(m, data_, g, o.lo, o.hi);
    if (o.hi.z() < floor_height_) continue;  // the floor
    obstacles_.push_back(o);
  }
}

void CollisionChecker::Place(int g, const RigidTransform& X_WG) {
  Eigen::Map<Eigen::Vector3d>(data_->geom_xpos + 3 * g) = X_WG.translation();
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(data_->geom_xmat + 9 * g) = X_WG.linear();
}

Collision CollisionChecker::Against(int g, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int robot_link,
                                    const HeldObject& held, std::span<const int> ignore, double margin) {
  const mjModel* m = model_->model_;
  mjContact* buffer = reinterpret_cast<mjContact*>(narrow_.data());
  for (const Obstacle& o : obstacles_) {
    if (!Overlap(lo, hi, o.lo, o.hi)) continue;
    if (o.object >= 0 && (o.object == held.object || std::find(ignore.begin(), ignore.end(), o.object) != ignore.end())) {
      continue;
    }
    double depth;
    if (NarrowPhase(m, data_, g, o.geom, margin, buffer, depth) > 0 && depth > -margin) {
      return {true, robot_link, o.furniture_link, o.object, depth};
    }
  }
  return {};
}

Collision CollisionChecker::Check(const RigidTransform& X_WB, std::span<const double> q, const HeldObject& held,
                                  std::span<const int> ignore, double margin) {
  ++checks_;
  const mjModel* m = model_->model_;
  const model::RobotModel& robot = *model_->robot();
  kinematics::ForwardKinematics(robot, *fk_, q, X_WB);
  Eigen::Vector3d lo, hi;
  for (int g : robot_geoms_) {
    const int link = model_->body_robot_link_[m->geom_bodyid[g]];
    Place(g, fk_->X_WL(link) * geom_local_[g]);
    GeomBox(m, data_, g, lo, hi, margin);
    Collision c = Against(g, lo, hi, model_->geom_robot_link_[g], held, ignore, margin);
    if (c.colliding) return c;
  }
  if (held.gripper >= 0 && held.object >= 0) {
    const RigidTransform X_WO = fk_->X_WL(model_->palm_link(held.gripper)) * held.X_PO;
    for (int g : object_geoms_.at(held.object)) {
      Place(g, X_WO * geom_local_[g]);
      GeomBox(m, data_, g, lo, hi, margin);
      Collision c = Against(g, lo, hi, -1, held, ignore, margin);
      if (c.colliding) return c;
    }
  }
  return {};
}

Collision CollisionChecker::CheckLinks(const RigidTransform& X_WB, std::span<const double> q,
                                       std::span<const std::uint8_t> links, double margin,
                                       std::span<const int> ignore) {
  ++checks_;
  const mjModel* m = model_->model_;
  kinematics::ForwardKinematics(*model_->robot(), *fk_, q, X_WB);
  Eigen::Vector3d lo, hi;
  for (int g : robot_geoms_) {
    const int link = model_->body_robot_link_[m->geom_bodyid[g]];
    if (link < 0 || link >= static_cast<int>(links.size()) || !links[link]) continue;
    Place(g, fk_->X_WL(link) * geom_local_[g]);
    GeomBox(m, data_, g, lo, hi, margin);
    Collision c = Against(g, lo, hi, model_->geom_robot_link_[g], {}, ignore, margin);
    if (c.colliding) return c;
  }
  return {};
}

}  // namespace deimos::sim
