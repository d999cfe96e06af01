#include "deimos/sim/simulation.h"

#include <mujoco/mujoco.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace deimos::sim {

Result<std::unique_ptr<Simulation>> Simulation::Create(const WorldModel& world, const MjcfOptions& options) {
  auto mjcf = GenerateMjcf(world, options);
  if (!mjcf.ok()) return mjcf.error();
  // MuJoCo 2.2 reads MJCF from a file.
  static int counter = 0;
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
  sim->furniture_prefix_ = world.furniture->name() + "/";
  for (const WorldObject& o : world.objects) sim->object_body_.push_back(mj_name2id(m, mjOBJ_BODY, o.name.c_str()));
  mj_forward(m, sim->data_);
  return sim;
}

Simulation::~Simulation() {
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

void Simulation::Step(double seconds) {
  const int steps = static_cast<int>(std::lround(seconds / model_->opt.timestep));
  for (int i = 0; i < steps; ++i) mj_step(model_, data_);
}

void Simulation::Reset() {
  mj_resetData(model_, data_);
  mj_forward(model_, data_);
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
