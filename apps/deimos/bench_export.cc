// deimos bench export: URDF -> glb time and size for every shared robot.
#include <iomanip>
#include <iostream>

#include "bench_common.h"
#include "deimos/common/test_robots.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/rig/gltf_export.h"

namespace deimos::app {

namespace fs = std::filesystem;

int BenchExport(const BenchArgs& args, const fs::path& shared) {
  const int repeat = args.repeat > 0 ? args.repeat : 5;
  if (!args.json) {
    std::cout << "deimos bench export: load + export to glb in memory (median of " << repeat
              << "), full meshes and textures; the reference needed Blender 2.79, phobos and hand edits\n"
                 "goal: the PR2 with full meshes in <= 0.5 s\n\n"
              << std::left << std::setw(12) << "robot" << std::right << std::setw(7) << "links" << std::setw(11)
              << "vertices" << std::setw(10) << "textures" << std::setw(10) << "size MB" << std::setw(10) << "load s"
              << std::setw(11) << "export s" << std::setw(10) << "total s" << "\n";
  }
  int failures = 0;
  for (const testing::SharedRobot& r : testing::kSharedRobots) {
    model::UrdfLoadOptions options;
    options.package_path = {shared / "robots", shared / "worlds"};
    std::vector<double> load_s, export_s, total_s;
    rig::GltfExportStats stats;
    bool ok = true;
    for (int i = 0; i < repeat && ok; ++i) {
      Diagnostics d;
      const auto t0 = BenchClock::now();
      auto robot = model::LoadUrdfFile(shared / r.path, options, d);
      const auto t1 = BenchClock::now();
      ok = robot.ok();
      if (!ok) break;
      auto glb = rig::ExportGlb(**robot, {}, d, &stats);
      const auto t2 = BenchClock::now();
      ok = glb.ok();
      load_s.push_back(Seconds(t1 - t0));
      export_s.push_back(Seconds(t2 - t1));
      total_s.push_back(Seconds(t2 - t0));
    }
    if (!ok) {
      std::cerr << "deimos bench export: " << r.name << " failed\n";
      ++failures;
      continue;
    }
    const double mb = static_cast<double>(stats.bytes) / 1e6;
    if (args.json) {
      std::cout << Json{{"area", "export"},          {"robot", r.name},
                        {"links", stats.links},       {"vertices", stats.vertices},
                        {"textures", stats.textures}, {"bytes", stats.bytes},
                        {"load_s", Quantile(load_s, 0.5)}, {"export_s", Quantile(export_s, 0.5)},
                        {"total_s", Quantile(total_s, 0.5)}}
                       .dump()
                << std::endl;
    } else {
      std::cout << std::left << std::setw(12) << r.name << std::right << std::setw(7) << stats.links << std::setw(11)
                << stats.vertices << std::setw(10) << stats.textures << std::fixed << std::setprecision(1)
                << std::setw(10) << mb << std::setprecision(3) << std::setw(10) << Quantile(load_s, 0.5)
                << std::setw(11) << Quantile(export_s, 0.5) << std::setw(10) << Quantile(total_s, 0.5)
                << std::defaultfloat << std::endl;
    }
  }
  return failures ? 1 : 0;
}

}  // namespace deimos::app
