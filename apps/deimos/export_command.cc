// deimos export: a robot's (or world's) rigged glTF 2.0 binary, or FBX through Blender.
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "cli_common.h"
#include "deimos/rig/gltf_export.h"

namespace deimos::app {

namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  RobotArgs robot;
  fs::path output;
  std::vector<std::string> pose;
  bool child_meshes = false;
  bool sweep = false;
  std::string format = "glb";
  bool quiet = false;
};

void ProgressBar(int done, int total) {
  const int width = 30;
  const int filled = total ? width * done / total : width;
  std::cerr << "\r  meshes [" << std::string(filled, '#') << std::string(width - filled, ' ') << "] " << done << "/"
            << total << std::flush;
  if (done == total) std::cerr << "\n";
}

int Run(const ExportArgs& args) {
  const auto t0 = std::chrono::steady_clock::now();
  if (args.format != "glb" && args.format != "fbx") {
    std::cerr << "deimos export: unknown format '" << args.format << "' (glb or fbx)\n";
    return 2;
  }
  Diagnostics diagnostics;
  auto robot = LoadRobot(args.robot, diagnostics);
  if (!robot) {
    std::cerr << diagnostics.Format() << "deimos export: " << args.robot.urdf.string() << " did not load\n";
    return 1;
  }
  rig::GltfExportOptions options;
  options.q = robot->ZeroConfiguration();
  if (auto bad = ApplyPose(*robot, args.pose, options.q)) {
    std::cerr << "deimos export: " << *bad << "\n";
    return 2;
  }
  options.child_meshes = args.child_meshes;
  options.sweep = args.sweep;
  int visuals = 0;
  for (const auto& l : robot->links()) visuals += static_cast<int>(l.visuals.size());
  if (!args.quiet && isatty(STDERR_FILENO) && visuals >= 20) options.progress = ProgressBar;
  rig::GltfExportStats stats;
  auto glb = rig::ExportGlb(*robot, options, diagnostics, &stats);
  std::cerr << diagnostics.Format(Severity::kWarning);
  if (!glb.ok()) {
    std::cerr << "deimos export: " << glb.error().message << "\n";
    return 1;
  }
  fs::path glb_path = args.output;
  if (args.format == "fbx") glb_path = fs::temp_directory_path() / (args.output.stem().string() + ".deimos.glb");
  {
    std::ofstream out(glb_path, std::ios::binary);
    out << *glb;
    if (!out.flush()) {
      std::cerr << "deimos export: cannot write " << glb_path.string() << "\n";
      return 1;
    }
  }
  if (args.format == "fbx") {
    // assimp's FBX writer produces files nobody can read; Blender's own exporter is the reference.
    if (std::system("command -v blender >/dev/null 2>&1") != 0) {
      std::cerr << "deimos export: --format fbx needs Blender (apt-get install blender python3-numpy); "
                   "the glb is at " << glb_path.string() << "\n";
      return 1;
    }
    const fs::path script = fs::path(DEIMOS_SOURCE_DIR) / "scripts/blender_glb_to_fbx.py";
    const std::string command = "blender --background --factory-startup --python '" + script.string() + "' -- '" +
                                glb_path.string() + "' '" + args.output.string() + "' > /dev/null 2>&1";
    if (std::system(command.c_str()) != 0 || !fs::exists(args.output)) {
      std::cerr << "deimos export: Blender could not convert " << glb_path.string() << " to FBX\n";
      return 1;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!args.quiet) {
    std::cout << "wrote " << args.output.string() << ": " << stats.links << " links, " << stats.primitives
              << " primitives, " << stats.vertices << " vertices, " << stats.textures << " textures, "
              << std::fixed << std::setprecision(1) << static_cast<double>(fs::file_size(args.output)) / 1e6
              << " MB, " << std::setprecision(2) << seconds << " s";
    if (stats.missing) std::cout << "; " << stats.missing << " visuals left out (see warnings)";
    std::cout << "\n";
  }
  return 0;
}

}  // namespace

void AddExportCommand(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand("export", "Write the robot as a rigged glTF 2.0 binary (or FBX via Blender)");
  AddRobotArgs(*cmd, args->robot);
  cmd->add_option("-o,--output", args->output, "file to write (robot.glb)")->required();
  cmd->add_option("--pose", args->pose, "JOINT=VALUE of the exported pose (repeatable; others at zero, clamped)");
  cmd->add_flag("--child-meshes", args->child_meshes, "visuals as child mesh nodes instead of one skinned mesh");
  cmd->add_flag("--sweep", args->sweep, "add an animation moving each DOF through its range");
  cmd->add_option("--format", args->format, "glb (default) or fbx (through Blender's exporter)");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress bar and no summary");
  cmd->callback([args] { throw ExitCode{Run(*args)}; });
}

}  // namespace deimos::app
