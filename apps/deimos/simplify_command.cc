// deimos simplify: a robot with simple geometry and the original's exact kinematics.
#include <fstream>
#include <iostream>

#include "cli_common.h"
#include "deimos/model/resource_resolver.h"
#include "deimos/rig/simplify.h"

namespace deimos::app {

namespace {

struct SimplifyArgs {
  std::filesystem::path input;
  std::filesystem::path output;
  std::vector<std::filesystem::path> package_path;
  std::string note;
  bool repair_inertias = false;
  double decimate = 0;
  std::string mesh_dir = "meshes";
};

int Run(const SimplifyArgs& args) {
  Diagnostics diagnostics;
  rig::SimplifyOptions options;
  options.package_path = model::PackageSearchPath(args.package_path);
  options.note = args.note;
  options.repair_inertias = args.repair_inertias;
  options.decimate = args.decimate;
  options.mesh_dir = args.output.parent_path() / args.mesh_dir;
  options.mesh_uri = std::filesystem::path(args.mesh_dir).generic_string() + "/";
  rig::SimplifyStats stats;
  auto text = rig::SimplifyUrdf(args.input, options, diagnostics, &stats);
  std::cerr << diagnostics.Format(Severity::kWarning);
  if (!text.ok()) {
    std::cerr << "deimos simplify: " << args.input.string() << " did not load\n";
    return 1;
  }
  std::ofstream out(args.output, std::ios::binary);
  out << *text;
  if (!out.flush()) {
    std::cerr << "deimos simplify: cannot write " << args.output.string() << "\n";
    return 1;
  }
  std::cout << "wrote " << args.output.string() << ": " << stats.meshes_replaced << " meshes replaced ("
            << stats.boxes << " boxes, " << stats.cylinders << " cylinders, " << stats.spheres << " spheres), "
            << stats.meshes_missing << " missing and left out, " << stats.textures_removed << " textures removed";
  if (args.repair_inertias) std::cout << ", " << stats.inertias_repaired << " inertias repaired";
  if (args.decimate > 0) {
    std::cout << "; " << stats.visuals_decimated << " visuals decimated into " << stats.meshes_written << " meshes in "
              << options.mesh_dir.string() << " (" << stats.triangles_before << " -> " << stats.triangles_after
              << " triangles, " << (stats.bytes_written + 512) / 1024 << " KiB with textures)";
  }
  std::cout << "\n";
  return 0;
}

}  // namespace

void AddSimplifyCommand(CLI::App& app) {
  auto args = std::make_shared<SimplifyArgs>();
  CLI::App* cmd = app.add_subcommand(
      "simplify", "Replace every mesh of a URDF by a fitted box, cylinder or sphere (visual meshes: or decimate them)");
  cmd->add_option("robot", args->input, "URDF file")->required();
  cmd->add_option("-o,--output", args->output, "URDF file to write")->required();
  cmd->add_option("--package-path", args->package_path, "folder to look up package:// URIs in (repeatable)");
  cmd->add_option("--note", args->note, "a line for the header comment (e.g. source and licence)");
  cmd->add_flag("--repair-inertias", args->repair_inertias,
                "make inertias that break the triangle inequality the nearest valid ones (named in the header)");
  cmd->add_option("--decimate", args->decimate,
                  "keep visual meshes, with at most this share of their triangles (0..1), as OBJ beside the output")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--mesh-dir", args->mesh_dir, "folder for the decimated meshes, relative to the output's (default: meshes)");
  cmd->callback([args] { throw ExitCode{Run(*args)}; });
}

}  // namespace deimos::app
