#include "deimos/rig/simplify.h"

#include <tinyxml2.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "deimos/model/resource_resolver.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/rig/decimate.h"
#include "deimos/rig/mesh_import.h"

namespace deimos::rig {

namespace fs = std::filesystem;
using tinyxml2::XMLElement;

namespace {

constexpr double kMinExtent = 1e-4;  // m; flat meshes still get a thin solid

// Tries every primitive in the frame with rotation R (columns = axes in G).
void TryFrame(std::span<const Eigen::Vector3d> points, const Eigen::Matrix3d& R, FittedPrimitive& best) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = Eigen::Vector3d::Constant(-INFINITY);
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d local = R.transpose() * p;
    lo = lo.cwiseMin(local);
    hi = hi.cwiseMax(local);
  }
  const Eigen::Vector3d extent = (hi - lo).cwiseMax(kMinExtent);
  const Eigen::Vector3d centre = 0.5 * (hi + lo);
  auto consider = [&](model::Geometry g, const Eigen::Matrix3d& R_GP, double volume) {
    if (volume >= best.volume) return;
    best.geometry = g;
    best.X_GP.linear() = R_GP;
    best.X_GP.translation() = R * centre;
    best.volume = volume;
  };
  model::Geometry box;
  box.type = model::GeometryType::kBox;
  box.box_size = extent;
  consider(box, R, extent.prod());

  double sphere_r2 = 0;
  Eigen::Vector3d cyl_r2 = Eigen::Vector3d::Zero();  // squared radius about each axis
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d d = R.transpose() * p - centre;
    sphere_r2 = std::max(sphere_r2, d.squaredNorm());
    cyl_r2 = cyl_r2.cwiseMax(Eigen::Vector3d(d.y() * d.y() + d.z() * d.z(), d.x() * d.x() + d.z() * d.z(),
                                             d.x() * d.x() + d.y() * d.y()));
  }
  model::Geometry sphere;
  sphere.type = model::GeometryType::kSphere;
  sphere.radius = std::max(std::sqrt(sphere_r2), kMinExtent / 2);
  consider(sphere, R, 4.0 / 3.0 * std::numbers::pi * std::pow(sphere.radius, 3));

  // A URDF cylinder runs along its z; turn z onto axis k of the frame.
  const Eigen::Matrix3d z_to_axis[3] = {
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix(),
      Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),
      Eigen::Matrix3d::Identity()};
  for (int k = 0; k < 3; ++k) {
    model::Geometry cylinder;
    cylinder.type = model::GeometryType::kCylinder;
    cylinder.radius = std::max(std::sqrt(cyl_r2(k)), kMinExtent / 2);
    cylinder.length = extent(k);
    consider(cylinder, R * z_to_axis[k], std::numbers::pi * cylinder.radius * cylinder.radius * cylinder.length);
  }
}

std::string Format(double v) {
  if (std::abs(v) < 5e-10) v = 0;  // no "-0" or 1e-17 noise in the output
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string Format3(const Eigen::Vector3d& v) { return Format(v.x()) + " " + Format(v.y()) + " " + Format(v.z()); }

Eigen::Vector3d ParseVector(const char* text, const Eigen::Vector3d& fallback) {
  if (!text) return fallback;
  std::istringstream in(text);
  Eigen::Vector3d v;
  if (!(in >> v.x() >> v.y() >> v.z())) return fallback;
  return v;
}

XMLElement* EnsureFirstChild(XMLElement* parent, const char* name) {
  if (XMLElement* e = parent->FirstChildElement(name)) return e;
  XMLElement* e = parent->GetDocument()->NewElement(name);
  parent->InsertFirstChild(e);
  return e;
}

}  // namespace

FittedPrimitive FitPrimitive(std::span<const Eigen::Vector3d> points) {
  if (points.empty()) throw std::invalid_argument("FitPrimitive(): no points");
  FittedPrimitive best;
  best.volume = INFINITY;
  TryFrame(points, Eigen::Matrix3d::Identity(), best);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::Matrix3d axes = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors();
  if (axes.determinant() < 0) axes.col(0) = -axes.col(0);
  if (axes.allFinite()) TryFrame(points, axes, best);
  return best;
}

namespace {

// An <inertia> element whose principal moments break the triangle inequality, made the nearest
// valid one (see SimplifyOptions::repair_inertias); `change` says "a, b, c -> a', b', c'".
bool RepairInertia(XMLElement* inertia, std::string& change) {
  auto get = [&](const char* name) { return inertia->DoubleAttribute(name, 0.0); };
  Eigen::Matrix3d I;
  I << get("ixx"), get("ixy"), get("ixz"), get("ixy"), get("iyy"), get("iyz"), get("ixz"), get("iyz"), get("izz");
  if (!I.allFinite()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(I);
  Eigen::Vector3d m = eig.eigenvalues();  // ascending
  if (m(0) < 0 || m(0) + m(1) >= m(2) * (1 - 1e-6) - 1e-12) return false;  // valid, or not ours to guess (negative)
  const Eigen::Vector3d before = m;
  const double raise = (m(2) - m(0) - m(1)) / 2;
  m(0) += raise;
  m(1) += raise;
  Eigen::Matrix3d J = eig.eigenvectors() * m.asDiagonal() * eig.eigenvectors().transpose();
  // Products that were zero stay exactly zero (a diagonal tensor stays diagonal).
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      if (r != c && I(r, c) == 0) J(r, c) = 0;
    }
  }
  inertia->SetAttribute("ixx", Format(J(0, 0)).c_str());
  inertia->SetAttribute("ixy", Format(J(0, 1)).c_str());
  inertia->SetAttribute("ixz", Format(J(0, 2)).c_str());
  inertia->SetAttribute("iyy", Format(J(1, 1)).c_str());
  inertia->SetAttribute("iyz", Format(J(1, 2)).c_str());
  inertia->SetAttribute("izz", Format(J(2, 2)).c_str());
  change = Format(before(0)) + ", " + Format(before(1)) + ", " + Format(before(2)) + " -> " + Format(m(0)) + ", " +
           Format(m(1)) + ", " + Format(m(2));
  return true;
}

}  // namespace

Result<std::string> SimplifyUrdf(const fs::path& input, const SimplifyOptions& options, Diagnostics& diagnostics,
                                 SimplifyStats* stats_out) {
  if (!(options.decimate >= 0 && options.decimate <= 1)) {
    return InvalidInput("decimate: " + Format(options.decimate) + " is not a share of the triangles in (0, 1]");
  }
  model::UrdfLoadOptions load;
  load.package_path = options.package_path;
  auto robot = model::LoadUrdfFile(input, load, diagnostics);
  if (!robot.ok()) return robot.error();

  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(input.c_str()) != tinyxml2::XML_SUCCESS) {
    return InvalidInput(input.string() + ": cannot re-read the file");
  }
  XMLElement* root = doc.RootElement();
  const model::ResourceResolver resolver(options.package_path);
  std::map<std::pair<std::string, std::string>, FittedPrimitive> fitted;  // (file, scale) -> fit
  SimplifyStats stats;
  const std::string file = input.string();
  std::map<fs::path, std::string> written;      // source mesh file -> the OBJ written for it
  std::map<fs::path, std::string> textures;     // source texture -> its copy beside the OBJs
  if (options.decimate > 0) {
    std::error_code ec;
    fs::create_directories(options.mesh_dir, ec);
    if (ec) return Error{ErrorCode::kIo, options.mesh_dir.string() + ": cannot create: " + ec.message()};
  }
  // The visual mesh at `path`, decimated and written once; its URI in the new URDF.
  auto decimated = [&](const fs::path& path, const ImportedScene& scene) -> Result<std::string> {
    if (auto it = written.find(path); it != written.end()) return options.mesh_uri + it->second;
    ImportedScene out;
    out.materials = scene.materials;
    out.has_materials = scene.has_materials;
    for (const ImportedMesh& m : scene.meshes) {
      DecimateResult d = DecimateMesh(m, options.decimate);
      stats.triangles_before += d.triangles_before;
      stats.triangles_after += d.triangles_after;
      out.meshes.push_back(std::move(d.mesh));
    }
    const std::string name = NameInFolder(path, ".obj", written);
    auto bytes = WriteObj(out, options.mesh_dir / name, textures);
    if (!bytes.ok()) return bytes.error();  // and the whole simplify fails
    stats.bytes_written += *bytes;
    ++stats.meshes_written;
    return options.mesh_uri + name;
  };

  for (XMLElement* link = root->FirstChildElement("link"); link; link = link->NextSiblingElement("link")) {
    const std::string link_name = link->Attribute("name");
    for (XMLElement* part = link->FirstChildElement(); part;) {
      XMLElement* next = part->NextSiblingElement();
      const std::string tag = part->Name();
      XMLElement* geometry = (tag == "visual" || tag == "collision") ? part->FirstChildElement("geometry") : nullptr;
      XMLElement* mesh = geometry ? geometry->FirstChildElement("mesh") : nullptr;
      if (!mesh) {
        part = next;
        continue;
      }
      const std::string uri = mesh->Attribute("filename") ? mesh->Attribute("filename") : "";
      const Eigen::Vector3d scale = ParseVector(mesh->Attribute("scale"), Eigen::Vector3d::Ones());
      auto path = resolver.Resolve(uri, input.parent_path());
      Result<ImportedScene> scene = path.ok() ? ImportMeshFile(*path) : Result<ImportedScene>(path.error());
      const auto key = std::make_pair(path.ok() ? path->string() : uri, Format3(scale));
      const bool keep_mesh = tag == "visual" && options.decimate > 0;  // decimated, not fitted
      if (!keep_mesh && !fitted.count(key) && scene.ok()) {
        std::vector<Eigen::Vector3d> points;
        for (const ImportedMesh& m : scene->meshes) {
          for (const Eigen::Vector3f& p : m.positions) points.push_back(p.cast<double>().cwiseProduct(scale));
        }
        fitted[key] = FitPrimitive(points);
      }
      if (!scene.ok()) {
        diagnostics.Warning(file, mesh->GetLineNum(),
                            "link '" + link_name + "': " + tag + " mesh '" + uri + "' left out: " +
                                scene.error().message);
        link->InsertAfterChild(part, doc.NewComment((" deimos simplify: " + tag + " mesh " + uri +
                                                     " was not found and is left out ").c_str()));
        link->DeleteChild(part);
        ++stats.meshes_missing;
        part = next;
        continue;
      }
      if (keep_mesh) {
        auto uri_out = decimated(*path, *scene);
        if (!uri_out.ok()) return uri_out.error();
        mesh->SetAttribute("filename", uri_out->c_str());
        ++stats.visuals_decimated;
        part = next;
        continue;
      }
      const FittedPrimitive& fit = fitted[key];
      XMLElement* origin = EnsureFirstChild(part, "origin");
      const RigidTransform X_LG = MakeTransformRpy(ParseVector(origin->Attribute("xyz"), Eigen::Vector3d::Zero()),
                                                   ParseVector(origin->Attribute("rpy"), Eigen::Vector3d::Zero()));
      const RigidTransform X_LP = X_LG * fit.X_GP;
      origin->SetAttribute("xyz", Format3(X_LP.translation()).c_str());
      origin->SetAttribute("rpy", Format3(RpyFromRotation(X_LP.linear())).c_str());
      XMLElement* shape = nullptr;
      switch (fit.geometry.type) {
        case model::GeometryType::kBox:
          shape = doc.NewElement("box");
          shape->SetAttribute("size", Format3(fit.geometry.box_size).c_str());
          ++stats.boxes;
          break;
        case model::GeometryType::kCylinder:
          shape = doc.NewElement("cylinder");
          shape->SetAttribute("radius", Format(fit.geometry.radius).c_str());
          shape->SetAttribute("length", Format(fit.geometry.length).c_str());
          ++stats.cylinders;
          break;
        default:
          shape = doc.NewElement("sphere");
          shape->SetAttribute("radius", Format(fit.geometry.radius).c_str());
          ++stats.spheres;
          break;
      }
      geometry->InsertAfterChild(mesh, shape);
      geometry->DeleteChild(mesh);
      ++stats.meshes_replaced;
      part = next;
    }
  }

  std::string repairs;  // for the header
  if (options.repair_inertias) {
    for (XMLElement* link = root->FirstChildElement("link"); link; link = link->NextSiblingElement("link")) {
      XMLElement* inertial = link->FirstChildElement("inertial");
      XMLElement* inertia = inertial ? inertial->FirstChildElement("inertia") : nullptr;
      if (!inertia) continue;
      std::string change;
      if (!RepairInertia(inertia, change)) continue;
      repairs += "  inertia of " + std::string(link->Attribute("name")) + ": principal moments " + change + "\n";
      ++stats.inertias_repaired;
    }
  }

  // Textures belong to the meshes' UV maps; primitives keep only colours.
  std::vector<XMLElement*> stack{root};
  while (!stack.empty()) {
    XMLElement* e = stack.back();
    stack.pop_back();
    if (std::string(e->Name()) == "material") {
      while (XMLElement* t = e->FirstChildElement("texture")) {
        e->DeleteChild(t);
        ++stats.textures_removed;
        if (!e->FirstChildElement("color")) {
          e->InsertEndChild(doc.NewElement("color"))->ToElement()->SetAttribute("rgba", "0.7 0.7 0.7 1");
        }
      }
    }
    if (std::string(e->Name()) == "gazebo") continue;
    for (XMLElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) stack.push_back(c);
  }

  const std::string what = options.decimate > 0
      ? "every collision mesh replaced by its smallest enclosing box, cylinder or sphere, every visual mesh\n"
        "  by a copy with at most " + Format(100 * options.decimate) + " % of its triangles (meshoptimizer; " + options.mesh_uri +
        ", textures kept);\n"
      : "every mesh replaced by its smallest enclosing box, cylinder or sphere;\n";
  std::string header = "\n  Generated by `deimos simplify` from " + input.filename().string() + ": " + what +
                       "  joints, limits, mimics, inertials and everything else kept unchanged" +
                       std::string(repairs.empty() ? ".\n" : " (but the inertias below).\n");
  if (!repairs.empty()) {
    header += "  Changed, because the source's inertias break the triangle inequality of a rigid body (the two smaller\n"
              "  principal moments raised by the same amount until they add up to the largest; axes, masses, centres of\n"
              "  mass and all kinematics unchanged):\n" + repairs;
  }
  if (!options.note.empty()) header += "  " + options.note + "\n";
  tinyxml2::XMLNode* first = doc.FirstChild();
  if (first && first->ToDeclaration()) {
    doc.InsertAfterChild(first, doc.NewComment(header.c_str()));
  } else {
    doc.InsertFirstChild(doc.NewComment(header.c_str()));
    doc.InsertFirstChild(doc.NewDeclaration());
  }
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  if (stats_out) *stats_out = stats;
  return std::string(printer.CStr());
}

}  // namespace deimos::rig
