// The HDF5 export, in robomimic's layout.
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "deimos/record/export_util.h"

namespace deimos::record {

namespace fs = std::filesystem;
using nlohmann::json;
using internal::EachFrame;
using internal::ToPose;
using internal::ToTransform;

namespace {

// Closes an HDF5 handle when it goes out of scope.
struct H5 {
  hid_t id = -1;
  herr_t (*close)(hid_t) = nullptr;
  H5(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  ~H5() {
    if (id >= 0 && close) close(id);
  }
  H5(const H5&) = delete;
  H5& operator=(const H5&) = delete;
  operator hid_t() const { return id; }
};

Status WriteMatrix(hid_t group, const std::string& name, const std::vector<double>& data, hsize_t rows, hsize_t cols,
                   const std::string& file) {
  const hsize_t dims[2] = {rows, cols};
  const int rank = cols == 0 ? 1 : 2;
  H5 space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
  H5 props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (rows > 0) {
    const hsize_t chunk[2] = {std::min<hsize_t>(rows, 1024), std::max<hsize_t>(cols, 1)};
    H5Pset_chunk(props, rank, chunk);
    H5Pset_deflate(props, 4);
  }
  H5 set(H5Dcreate2(group, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, props, H5P_DEFAULT), H5Dclose);
  if (set < 0 || (rows > 0 && H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)) {
    return Error{ErrorCode::kIo, file + ": cannot write dataset " + name};
  }
  return {};
}

void StringAttribute(hid_t where, const std::string& name, const std::string& value) {
  H5 type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  H5 space(H5Screate(H5S_SCALAR), H5Sclose);
  H5 attr(H5Acreate2(where, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const char* p = value.c_str();
  H5Awrite(attr, type, &p);
}

void IntAttribute(hid_t where, const std::string& name, std::int64_t value) {
  H5 space(H5Screate(H5S_SCALAR), H5Sclose);
  H5 attr(H5Acreate2(where, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(attr, H5T_NATIVE_INT64, &value);
}

}  // namespace

Status ExportHdf5(EpisodeStore& store, const std::vector<std::int64_t>& episodes, const fs::path& file,
                  const ExportOptions& options) {
  if (episodes.empty()) return InvalidInput("HDF5 export: no episodes given");
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors come back as Status, not printed
  H5 f(H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (f < 0) return Error{ErrorCode::kIo, file.string() + ": cannot create the HDF5 file"};
  H5 data(H5Gcreate2(f, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  std::int64_t total = 0;
  EpisodeInfo first;
  for (size_t k = 0; k < episodes.size(); ++k) {
    auto info = store.Get(episodes[k]);
    if (!info.ok()) return info.error();
    if (k == 0) first = *info;
    if (info->dofs != first.dofs || info->objects != first.objects || info->arms != first.arms) {
      return InvalidInput("HDF5 export: episode " + std::to_string(episodes[k]) +
                          " has other DOFs, objects or arms than episode " + std::to_string(first.id) +
                          " (one file holds one robot in one world)");
    }
    const size_t nq = info->dofs.size(), no = info->objects.size(), na = info->arms.size(), nf = info->furniture_dofs.size();
    const size_t state_width = 7 + nq + 7 * no + nf;
    const size_t action_width = 8 * na + 3;
    std::vector<double> actions, states, base, q, objects, furniture, eef_pos, eef_quat, gripper, attached, input, targets;
    std::int64_t n = 0;
    size_t input_width = 0;
    std::vector<Frame> slim;  // what FindPickAndPlaces looks at
    Status s = EachFrame(store, *info, options, [&](const Frame& fr) -> Status {
      ++n;
      slim.push_back(PickAndPlaceView(fr));
      // actions: per arm the hand's target (7) and the gripper closure, then the base (x, y, yaw).
      for (const ArmFrame& a : fr.arms) {
        actions.insert(actions.end(), a.target.begin(), a.target.end());
        actions.push_back(a.gripper);
        targets.insert(targets.end(), a.target.begin(), a.target.end());
        gripper.push_back(a.gripper);
        attached.push_back(a.attached ? 1 : 0);
      }
      const RigidTransform X_WB = ToTransform(fr.base);
      actions.push_back(fr.base[0]);
      actions.push_back(fr.base[1]);
      actions.push_back(YawOf(X_WB));
      // states: what the simulation needs to be put back: base, q, objects, furniture.
      states.insert(states.end(), fr.base.begin(), fr.base.end());
      states.insert(states.end(), fr.q.begin(), fr.q.end());
      for (const Pose7& p : fr.objects) states.insert(states.end(), p.begin(), p.end());
      states.insert(states.end(), fr.furniture_q.begin(), fr.furniture_q.end());
      base.insert(base.end(), fr.base.begin(), fr.base.end());
      q.insert(q.end(), fr.q.begin(), fr.q.end());
      for (const Pose7& p : fr.objects) objects.insert(objects.end(), p.begin(), p.end());
      furniture.insert(furniture.end(), fr.furniture_q.begin(), fr.furniture_q.end());
      if (options.tool_poses) {
        const std::vector<Pose7> tools = options.tool_poses(fr);
        if (tools.size() != na) return InvalidInput("HDF5 export: tool poses do not match the episode's arms");
        for (const Pose7& p : tools) {
          eef_pos.insert(eef_pos.end(), p.begin(), p.begin() + 3);
          eef_quat.insert(eef_quat.end(), p.begin() + 3, p.end());
        }
      }
      if (input_width == 0) input_width = fr.input.size();
      if (fr.input.size() != input_width) return InvalidInput("HDF5 export: the operator input changes width");
      input.insert(input.end(), fr.input.begin(), fr.input.end());
      return {};
    });
    if (!s.ok()) return s;
    const std::string name = "demo_" + std::to_string(k);
    H5 demo(H5Gcreate2(data, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (demo < 0) return Error{ErrorCode::kIo, file.string() + ": cannot create data/" + name};
    IntAttribute(demo, "num_samples", n);
    IntAttribute(demo, "episode", info->id);
    StringAttribute(demo, "task", info->task);
    StringAttribute(demo, "outcome", info->outcome);  // "" when not judged
    StringAttribute(demo, "robot_urdf", info->robot_urdf);
    StringAttribute(demo, "world_hash", info->world_hash);
    auto events = store.Events(info->id);
    if (!events.ok()) return events.error();
    json ev = json::array(), picks = json::array();
    for (const EventRecord& e : *events) {
      ev.push_back({{"t", e.t}, {"kind", e.kind}, {"subject", e.subject}, {"other", e.other}, {"value", e.value}});
    }
    for (const PickAndPlace& p : FindPickAndPlaces(*info, *events, slim)) picks.push_back(PickAndPlaceJson(p));
    StringAttribute(demo, "events", ev.dump());
    StringAttribute(demo, "pick_and_places", picks.dump());
    const hsize_t rows = static_cast<hsize_t>(n);
    std::vector<double> rewards(static_cast<size_t>(n), 0.0), dones(static_cast<size_t>(n), 0.0);
    if (n > 0) dones.back() = 1;
    const std::string fname = file.string();
    for (Status w : {WriteMatrix(demo, "actions", actions, rows, action_width, fname),
                     WriteMatrix(demo, "states", states, rows, state_width, fname),
                     WriteMatrix(demo, "rewards", rewards, rows, 0, fname),
                     WriteMatrix(demo, "dones", dones, rows, 0, fname)}) {
      if (!w.ok()) return w;
    }
    H5 obs(H5Gcreate2(demo, "obs", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    std::vector<Status> written = {
        WriteMatrix(obs, "robot0_base_pose", base, rows, 7, fname),
        WriteMatrix(obs, "robot0_joint_pos", q, rows, nq, fname),
        WriteMatrix(obs, "robot0_gripper_closure", gripper, rows, na, fname),
        WriteMatrix(obs, "robot0_arm_attached", attached, rows, na, fname),
        WriteMatrix(obs, "robot0_hand_target", targets, rows, 7 * na, fname),
        WriteMatrix(obs, "object", objects, rows, 7 * no, fname),
        WriteMatrix(obs, "furniture_q", furniture, rows, nf, fname),
        WriteMatrix(obs, "operator_input", input, rows, input_width, fname)};
    if (options.tool_poses) {
      written.push_back(WriteMatrix(obs, "robot0_eef_pos", eef_pos, rows, 3 * na, fname));
      written.push_back(WriteMatrix(obs, "robot0_eef_quat", eef_quat, rows, 4 * na, fname));
    }
    for (const Status& w : written) {
      if (!w.ok()) return w;
    }
    total += n;
  }
  IntAttribute(data, "total", total);
  const json env = {{"env_name", "deimos/" + first.world},
                    {"type", 4},
                    {"env_kwargs",
                     {{"robot", first.robot}, {"profile", first.profile}, {"world", first.world}, {"world_hash", first.world_hash}, {"rate", first.rate},
                      {"dofs", first.dofs}, {"objects", first.objects}, {"arms", first.arms},
                      {"furniture_dofs", first.furniture_dofs},
                      {"actions", "per arm: hand target x y z qx qy qz qw, gripper closure 0..1; then base x, y, yaw"},
                      {"states", "base pose 7, joint positions, object poses 7 each, furniture joints"}}}};
  StringAttribute(data, "env_args", env.dump());
  if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) return Error{ErrorCode::kIo, file.string() + ": cannot write"};
  return {};
}

}  // namespace deimos::record
