#include "deimos/rig/gltf_export.h"

#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/rig/mesh_import.h"
#include "deimos/rig/tessellate.h"

namespace deimos::rig {

namespace fs = std::filesystem;
using tinygltf::Value;

namespace {

// ROS (x forward, y left, z up) to glTF (y up): a rotation of -90 degrees about x.
const Eigen::Quaterniond kZupToYup(Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitX()));

class Builder {
 public:
  tinygltf::Model gltf;

  int View(const void* data, size_t bytes, int target) {
    auto& buffer = gltf.buffers[0].data;
    while (buffer.size() % 4) buffer.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buffer.size();
    view.byteLength = bytes;
    view.target = target;
    buffer.insert(buffer.end(), static_cast<const unsigned char*>(data), static_cast<const unsigned char*>(data) + bytes);
    gltf.bufferViews.push_back(view);
    return static_cast<int>(gltf.bufferViews.size()) - 1;
  }

  template <class T>
  int Accessor(const std::vector<T>& items, int component, int type, int target, bool bounds = false, int width = 3) {
    tinygltf::Accessor a;
    a.bufferView = View(items.data(), items.size() * sizeof(T), target);
    a.componentType = component;
    a.type = type;
    a.count = items.size() * sizeof(T) / (ComponentSize(component) * width);
    if (bounds) {  // POSITION needs exact min/max of the stored floats
      std::vector<double> lo(width, INFINITY), hi(width, -INFINITY);
      const float* f = reinterpret_cast<const float*>(items.data());
      for (size_t i = 0; i < a.count; ++i) {
        for (int k = 0; k < width; ++k) {
          lo[k] = std::min(lo[k], static_cast<double>(f[i * width + k]));
          hi[k] = std::max(hi[k], static_cast<double>(f[i * width + k]));
        }
      }
      a.minValues = lo;
      a.maxValues = hi;
    }
    gltf.accessors.push_back(a);
    return static_cast<int>(gltf.accessors.size()) - 1;
  }

  static int ComponentSize(int component) {
    switch (component) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
      default: return 4;
    }
  }
};

Value Vec(const Eigen::Vector3d& v) { return Value(Value::Array{Value(v.x()), Value(v.y()), Value(v.z())}); }

void SetTransform(tinygltf::Node& node, const Eigen::Vector3d& p, Eigen::Quaterniond q) {
  q.normalize();
  if (!p.isZero(0)) node.translation = {p.x(), p.y(), p.z()};
  if (!q.isApprox(Eigen::Quaterniond::Identity(), 0)) node.rotation = {q.x(), q.y(), q.z(), q.w()};
}

std::string MimeType(const fs::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  return {};
}

// One primitive's worth of geometry, already in its output frame.
struct Piece {
  std::vector<float> positions, normals, uvs;
  std::vector<std::uint32_t> indices;
  int material = -1;
  int link = 0;
};

// ExportGlb's stages, sharing the glTF being built and the robot's pose.
class GlbWriter {
 public:
  GlbWriter(const model::RobotModel& model, const GltfExportOptions& options, std::vector<double> q, Diagnostics& diagnostics)
      : model_(model), options_(options), q_(std::move(q)), diagnostics_(diagnostics), fk_(model), file_(model.source().string()) {
    kinematics::ForwardKinematics(model_, fk_, q_);
    C_.linear() = kZupToYup.toRotationMatrix();
    stats_.links = model_.num_links();
    b_.gltf.asset.version = "2.0";
    b_.gltf.asset.generator = "Deimos rig (deimos export)";
    b_.gltf.buffers.emplace_back();
    for (const model::Link& l : model_.links()) taken_[l.name] = true;
    for (const model::Link& l : model_.links()) total_visuals_ += static_cast<int>(l.visuals.size());
  }
  void AddJointNodes();
  void AddVisual(int link, size_t visual);
  void AddPrimitives();
  void AddScene();
  void AddSweep();
  Result<std::string> Finish(GltfExportStats* stats);

 private:
  int TextureIndex(const fs::path& path, const std::string& owner);
  int MaterialIndex(const Eigen::Vector4d& rgba, const fs::path& texture, const std::string& name, const std::string& owner);
  std::string UniqueName(std::string name) {
    while (taken_.count(name)) name += "_";
    taken_[name] = true;
    return name;
  }

  const model::RobotModel& model_;
  const GltfExportOptions& options_;
  const std::vector<double> q_;
  Diagnostics& diagnostics_;
  kinematics::KinematicsData fk_;
  const std::string file_;
  RigidTransform C_ = RigidTransform::Identity();  // ROS z-up -> glTF y-up, the root node's rotation
  GltfExportStats stats_;
  Builder b_;
  std::map<std::string, bool> taken_;  // node and mesh names
  std::map<std::string, int> material_of_, image_of_;
  std::map<std::string, bool> reported_;
  std::map<std::string, Result<ImportedScene>> scenes_;
  std::vector<std::pair<int, std::vector<Piece>>> visuals_;  // (link, pieces) in output frames
  int total_visuals_ = 0, done_visuals_ = 0;
  tinygltf::Mesh skin_mesh_;
};

// Joint nodes, one per link, index = link index; each joint's URDF data in its extras.
void GlbWriter::AddJointNodes() {
  for (int li = 0; li < model_.num_links(); ++li) {
    const model::Link& link = model_.link(li);
    tinygltf::Node node;
    node.name = link.name;
    for (int j : link.child_joints) node.children.push_back(model_.joint(j).child_link);
    if (li == 0) {
      SetTransform(node, Eigen::Vector3d::Zero(), kZupToYup);
      node.extras = Value(Value::Object{{"robot", Value(model_.name())},
                                        {"link", Value(link.name)},
                                        {"up_axis_conversion", Value("ros_z_up_to_gltf_y_up")}});
    } else {
      const model::Joint& j = model_.joint(link.parent_joint);
      const RigidTransform X_PC = fk_.X_WL(link.parent_link).inverse() * fk_.X_WL(li);
      SetTransform(node, X_PC.translation(), Eigen::Quaterniond(X_PC.linear()));
      const Eigen::Vector4d oq = QuaternionXyzw(j.X_PJ);
      Value::Object joint{{"name", Value(j.name)},
                          {"type", Value(std::string(model::ToString(j.type)))},
                          {"axis", Vec(j.axis)},
                          {"origin_xyz", Vec(j.X_PJ.translation())},
                          {"origin_quat_xyzw", Value(Value::Array{Value(oq.x()), Value(oq.y()), Value(oq.z()), Value(oq.w())})},
                          {"position", Value(fk_.joint_positions()[link.parent_joint])}};
      if (j.limits.has_position_limits) {
        joint["lower"] = Value(j.limits.lower);
        joint["upper"] = Value(j.limits.upper);
      }
      if (j.limits.velocity > 0) joint["velocity"] = Value(j.limits.velocity);
      if (j.mimic) {
        joint["mimic"] = Value(Value::Object{{"joint", Value(model_.joint(j.mimic->leader).name)},
                                             {"multiplier", Value(j.mimic->multiplier)},
                                             {"offset", Value(j.mimic->offset)}});
      }
      node.extras = Value(Value::Object{{"joint", Value(joint)}, {"link", Value(link.name)}});
    }
    b_.gltf.nodes.push_back(node);
  }
}

// The texture of an image file_, shared where equal; -1 (with a warning, once) if it cannot be used.
int GlbWriter::TextureIndex(const fs::path& path, const std::string& owner) {
  const std::string key = path.string();
  auto it = image_of_.find(key);
  if (it != image_of_.end()) return it->second;
  const std::string mime = MimeType(path);
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (mime.empty() || bytes.empty()) {
    if (!reported_[key]) {
      diagnostics_.Warning(file_, 0, owner + ": texture '" + key + "' left out (" +
                                       (mime.empty() ? "glTF takes PNG or JPEG" : "cannot read it") + ")");
      reported_[key] = true;
    }
    return image_of_[key] = -1;
  }
  tinygltf::Image image;
  image.name = path.stem().string();
  image.mimeType = mime;
  image.bufferView = b_.View(bytes.data(), bytes.size(), 0);
  b_.gltf.images.push_back(image);
  if (b_.gltf.samplers.empty()) {
    tinygltf::Sampler s;
    s.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
    s.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
    b_.gltf.samplers.push_back(s);
  }
  tinygltf::Texture t;
  t.source = static_cast<int>(b_.gltf.images.size()) - 1;
  t.sampler = 0;
  b_.gltf.textures.push_back(t);
  ++stats_.textures;
  return image_of_[key] = static_cast<int>(b_.gltf.textures.size()) - 1;
}

// A material of that colour and texture, shared where equal.
int GlbWriter::MaterialIndex(const Eigen::Vector4d& rgba, const fs::path& texture, const std::string& name,
                             const std::string& owner) {
  const int tex = texture.empty() ? -1 : TextureIndex(texture, owner);
  std::ostringstream key;
  key << rgba.transpose() << "|" << tex;
  auto it = material_of_.find(key.str());
  if (it != material_of_.end()) return it->second;
  tinygltf::Material m;
  m.name = name.empty() ? "material_" + std::to_string(b_.gltf.materials.size()) : name;
  m.pbrMetallicRoughness.baseColorFactor = {std::clamp(rgba(0), 0.0, 1.0), std::clamp(rgba(1), 0.0, 1.0),
                                            std::clamp(rgba(2), 0.0, 1.0), std::clamp(rgba(3), 0.0, 1.0)};
  m.pbrMetallicRoughness.metallicFactor = 0.0;
  m.pbrMetallicRoughness.roughnessFactor = 0.7;
  if (tex >= 0) m.pbrMetallicRoughness.baseColorTexture.index = tex;
  if (rgba(3) < 1.0) m.alphaMode = "BLEND";
  b_.gltf.materials.push_back(m);
  return material_of_[key.str()] = static_cast<int>(b_.gltf.materials.size()) - 1;
}

// One visual's geometry (a mesh file's meshes or a tessellated primitive) as pieces in their
// output frame; a child mesh node of its link with options_.child_meshes.
void GlbWriter::AddVisual(int li, size_t vi) {
  const model::Link& link = model_.link(li);
  const model::Visual& visual = link.visuals[vi];
  const std::string owner = "link '" + link.name + "'";
  if (options_.progress) options_.progress(++done_visuals_, total_visuals_);
  std::vector<ImportedMesh> meshes;
  std::vector<int> mesh_material;
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  const Eigen::Vector4d urdf_rgba = visual.material ? visual.material->rgba : model::Material().rgba;
  const fs::path urdf_texture = visual.material ? visual.material->texture_path : fs::path();
  const std::string urdf_name = visual.material ? visual.material->name : "";
  if (visual.geometry.type == model::GeometryType::kMesh) {
    if (visual.geometry.missing) {
      ++stats_.missing;  // reported by the loader
      return;
    }
    const std::string key = visual.geometry.mesh_path.string();
    auto it = scenes_.find(key);
    if (it == scenes_.end()) it = scenes_.emplace(key, ImportMeshFile(visual.geometry.mesh_path)).first;
    if (!it->second.ok()) {
      if (!reported_[key]) diagnostics_.Warning(file_, link.source_line, owner + ": " + it->second.error().message);
      reported_[key] = true;
      ++stats_.missing;
      return;
    }
    const ImportedScene& scene = *it->second;
    scale = visual.geometry.mesh_scale;
    for (const ImportedMesh& m : scene.meshes) {
      meshes.push_back(m);
      int mat;
      if (scene.has_materials && m.material >= 0 && m.material < static_cast<int>(scene.materials.size())) {
        const ImportedMaterial& im = scene.materials[m.material];
        if (im.texture.empty() && !im.texture_reference.empty() && !reported_[im.texture_reference]) {
          diagnostics_.Warning(file_, link.source_line, owner + ": texture '" + im.texture_reference + "' of " +
                                                          visual.geometry.mesh_path.string() + " not found");
          reported_[im.texture_reference] = true;
        }
        mat = MaterialIndex(im.base_color.cast<double>(), im.texture, "", owner);
      } else {
        mat = MaterialIndex(urdf_rgba, urdf_texture, urdf_name, owner);
      }
      mesh_material.push_back(mat);
    }
  } else {
    meshes.push_back(Tessellate(visual.geometry));
    mesh_material.push_back(MaterialIndex(urdf_rgba, urdf_texture, urdf_name, owner));
  }
  // Into the output frame: glTF world, y up (skinned; the bind pose is the exported pose) or
  // the visual's own frame (child meshes).
  const RigidTransform X = options_.child_meshes ? RigidTransform::Identity() : C_ * fk_.X_WL(li) * visual.X_LG;
  const Eigen::Matrix3d R = X.linear();
  const bool flip = scale.prod() < 0;  // a mirroring scale reverses the winding
  std::vector<Piece> pieces;
  for (size_t k = 0; k < meshes.size(); ++k) {
    const ImportedMesh& m = meshes[k];
    Piece p;
    p.link = li;
    p.material = mesh_material[k];
    bool textured = b_.gltf.materials[p.material].pbrMetallicRoughness.baseColorTexture.index >= 0;
    if (textured && m.uvs.size() != m.positions.size()) {  // no UVs: the same colour untextured
      const auto& f = b_.gltf.materials[p.material].pbrMetallicRoughness.baseColorFactor;
      p.material = MaterialIndex(Eigen::Vector4d(f[0], f[1], f[2], f[3]), {}, "", owner);
      textured = false;
    }
    for (size_t v = 0; v < m.positions.size(); ++v) {
      const Eigen::Vector3d pos = X * m.positions[v].cast<double>().cwiseProduct(scale);
      Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
      if (m.normals.size() == m.positions.size()) n = m.normals[v].cast<double>();
      n = R * n.cwiseQuotient(scale);
      // Degenerate triangles come out of assimp with zero or NaN normals; glTF needs unit ones.
      n = n.allFinite() && n.squaredNorm() > 1e-24 ? n.normalized() : Eigen::Vector3d(R.col(2));
      for (int c = 0; c < 3; ++c) p.positions.push_back(static_cast<float>(pos(c)));
      Eigen::Vector3f nf = n.cast<float>();
      nf.normalize();
      for (int c = 0; c < 3; ++c) p.normals.push_back(nf(c));
      if (textured) {
        p.uvs.push_back(m.uvs[v].x());
        p.uvs.push_back(1.0f - m.uvs[v].y());  // glTF's UV origin is top-left
      }
    }
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      p.indices.push_back(m.indices[t]);
      p.indices.push_back(m.indices[t + (flip ? 2 : 1)]);
      p.indices.push_back(m.indices[t + (flip ? 1 : 2)]);
    }
    if (p.indices.empty()) continue;
    stats_.vertices += static_cast<int>(m.positions.size());
    pieces.push_back(std::move(p));
  }
  if (options_.child_meshes && !pieces.empty()) {
    // A child node of the link, placed at the visual's origin.
    tinygltf::Mesh mesh;
    mesh.name = UniqueName(link.name + "_visual" + std::to_string(vi));
    visuals_.emplace_back(li, std::move(pieces));
    tinygltf::Node node;
    node.name = mesh.name;
    SetTransform(node, visual.X_LG.translation(), Eigen::Quaterniond(visual.X_LG.linear()));
    node.mesh = static_cast<int>(b_.gltf.meshes.size());
    b_.gltf.meshes.push_back(mesh);
    b_.gltf.nodes[li].children.push_back(static_cast<int>(b_.gltf.nodes.size()));
    b_.gltf.nodes.push_back(node);
  } else if (!pieces.empty()) {
    visuals_.emplace_back(li, std::move(pieces));
  }
}

// The primitives: one skinned mesh of them all (each vertex bound to its link), or one mesh per
// child node.
void GlbWriter::AddPrimitives() {
  const bool skinned = !options_.child_meshes;
  const int joint_component = model_.num_links() < 256 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE
                                                      : TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
  skin_mesh_.name = UniqueName(model_.name() + "_body");
  int child_mesh = 0;
  for (auto& [li, pieces] : visuals_) {
    std::vector<tinygltf::Primitive>& out =
        skinned ? skin_mesh_.primitives : b_.gltf.meshes[child_mesh++].primitives;
    for (Piece& p : pieces) {
      tinygltf::Primitive prim;
      prim.mode = TINYGLTF_MODE_TRIANGLES;
      prim.material = p.material;
      prim.attributes["POSITION"] = b_.Accessor(p.positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                               TINYGLTF_TARGET_ARRAY_BUFFER, true);
      prim.attributes["NORMAL"] = b_.Accessor(p.normals, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                             TINYGLTF_TARGET_ARRAY_BUFFER);
      if (!p.uvs.empty()) {
        prim.attributes["TEXCOORD_0"] = b_.Accessor(p.uvs, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2,
                                                   TINYGLTF_TARGET_ARRAY_BUFFER, false, 2);
      }
      const size_t n = p.positions.size() / 3;
      if (skinned) {
        std::vector<float> weights(4 * n, 0.0f);
        for (size_t v = 0; v < n; ++v) weights[4 * v] = 1.0f;
        if (joint_component == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) {
          std::vector<std::uint8_t> joints(4 * n, 0);
          for (size_t v = 0; v < n; ++v) joints[4 * v] = static_cast<std::uint8_t>(p.link);
          prim.attributes["JOINTS_0"] = b_.Accessor(joints, joint_component, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, false, 4);
        } else {
          std::vector<std::uint16_t> joints(4 * n, 0);
          for (size_t v = 0; v < n; ++v) joints[4 * v] = static_cast<std::uint16_t>(p.link);
          prim.attributes["JOINTS_0"] = b_.Accessor(joints, joint_component, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER, false, 4);
        }
        prim.attributes["WEIGHTS_0"] = b_.Accessor(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4,
                                                  TINYGLTF_TARGET_ARRAY_BUFFER, false, 4);
      }
      prim.indices = b_.Accessor(p.indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, false, 1);
      out.push_back(prim);
      ++stats_.primitives;
    }
  }
}

// The scene: the root joint node and, skinned, the mesh node with its skin.
void GlbWriter::AddScene() {
  tinygltf::Scene scene;
  scene.name = UniqueName(model_.name());  // loaders make scene and node names unique together
  scene.nodes.push_back(0);
  if (!options_.child_meshes && !skin_mesh_.primitives.empty()) {  // skinned
    // Inverse bind matrices: the inverse global transforms of the joint nodes at the exported
    // pose (root conversion included), so the bind pose is exactly the node pose (Blender's
    // importer builds its rest pose from them).
    std::vector<float> ibm;
    for (int li = 0; li < model_.num_links(); ++li) {
      const Eigen::Matrix4d M = (C_ * fk_.X_WL(li)).inverse().matrix();
      for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) ibm.push_back(static_cast<float>(M(r, c)));
      }
    }
    tinygltf::Skin skin;
    skin.name = model_.name() + "_skeleton";
    skin.skeleton = 0;
    for (int li = 0; li < model_.num_links(); ++li) skin.joints.push_back(li);
    skin.inverseBindMatrices = b_.Accessor(ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0, false, 16);
    b_.gltf.skins.push_back(skin);
    b_.gltf.meshes.push_back(skin_mesh_);
    tinygltf::Node mesh_node;
    mesh_node.name = skin_mesh_.name;
    mesh_node.mesh = static_cast<int>(b_.gltf.meshes.size()) - 1;
    mesh_node.skin = 0;
    scene.nodes.push_back(static_cast<int>(b_.gltf.nodes.size()));
    b_.gltf.nodes.push_back(mesh_node);
  }
  b_.gltf.scenes.push_back(scene);
  b_.gltf.defaultScene = 0;
}

// Each DOF in turn: from its exported value to lower, upper and back, 2 s each, 30 fps.
void GlbWriter::AddSweep() {
  constexpr int kFps = 30;
  constexpr double kPerDof = 2.0;
  const int frames_per_dof = static_cast<int>(kPerDof * kFps);
  std::vector<float> times;
  std::vector<std::vector<double>> poses;
  for (int d = 0; d < model_.num_dofs(); ++d) {
    const model::Dof& dof = model_.dofs()[d];
    const double lo = dof.bounded ? dof.lower : -std::numbers::pi;
    const double hi = dof.bounded ? dof.upper : std::numbers::pi;
    for (int f = 0; f < frames_per_dof; ++f) {
      const double s = static_cast<double>(f) / frames_per_dof;  // 0..1: q0 -> lo -> hi -> q0
      std::vector<double> qs = q_;
      if (s < 0.25) qs[d] = q_[d] + (lo - q_[d]) * (s / 0.25);
      else if (s < 0.75) qs[d] = lo + (hi - lo) * ((s - 0.25) / 0.5);
      else qs[d] = hi + (q_[d] - hi) * ((s - 0.75) / 0.25);
      times.push_back(static_cast<float>(d * kPerDof + static_cast<double>(f) / kFps));
      poses.push_back(qs);
    }
  }
  const int input = b_.Accessor(times, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 0, true, 1);
  tinygltf::Animation animation;
  animation.name = "sweep";
  kinematics::KinematicsData data(model_);
  std::vector<std::vector<float>> values(model_.num_joints());
  for (const auto& qs : poses) {
    kinematics::ForwardKinematics(model_, data, qs);
    for (int j = 0; j < model_.num_joints(); ++j) {
      const model::Joint& joint = model_.joint(j);
      if (joint.type == model::JointType::kFixed) continue;
      const RigidTransform X_PC = data.X_WL(joint.parent_link).inverse() * data.X_WL(joint.child_link);
      if (joint.type == model::JointType::kPrismatic) {
        for (int c = 0; c < 3; ++c) values[j].push_back(static_cast<float>(X_PC.translation()(c)));
      } else {
        const Eigen::Vector4d qq = QuaternionXyzw(X_PC);
        for (int c = 0; c < 4; ++c) values[j].push_back(static_cast<float>(qq(c)));
      }
    }
  }
  for (int j = 0; j < model_.num_joints(); ++j) {
    if (values[j].empty()) continue;
    const bool prismatic = model_.joint(j).type == model::JointType::kPrismatic;
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.interpolation = "LINEAR";
    sampler.output = b_.Accessor(values[j], TINYGLTF_COMPONENT_TYPE_FLOAT, prismatic ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_VEC4,
                                0, false, prismatic ? 3 : 4);
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
    channel.target_node = model_.joint(j).child_link;
    channel.target_path = prismatic ? "translation" : "rotation";
    animation.channels.push_back(channel);
  }
  b_.gltf.animations.push_back(animation);
}

Result<std::string> GlbWriter::Finish(GltfExportStats* stats_out) {
  b_.gltf.buffers[0].data.resize((b_.gltf.buffers[0].data.size() + 3) / 4 * 4, 0);
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&b_.gltf, out, false, true)) {
    return Error{ErrorCode::kIo, "cannot write the glTF binary"};
  }
  std::string bytes = out.str();
  stats_.bytes = bytes.size();
  if (stats_out) *stats_out = stats_;
  return bytes;
}

}  // namespace

Result<std::string> ExportGlb(const model::RobotModel& model, const GltfExportOptions& options,
                              Diagnostics& diagnostics, GltfExportStats* stats_out) {
  std::vector<double> q = options.q.empty() ? model.ZeroConfiguration() : options.q;
  if (static_cast<int>(q.size()) != model.num_dofs()) {
    throw std::invalid_argument("ExportGlb(): q has size " + std::to_string(q.size()) + ", expected " +
                                std::to_string(model.num_dofs()));
  }
  GlbWriter w(model, options, std::move(q), diagnostics);
  w.AddJointNodes();
  for (int li = 0; li < model.num_links(); ++li) {
    for (size_t vi = 0; vi < model.link(li).visuals.size(); ++vi) w.AddVisual(li, vi);
  }
  w.AddPrimitives();
  w.AddScene();
  if (options.sweep && model.num_dofs() > 0) w.AddSweep();
  return w.Finish(stats_out);
}

}  // namespace deimos::rig
