// deimos bench embody: per-frame mapping time (both arms) and how much of a table-setting
// session the grippers stay attached, for the PR2 and TIAGo dual.
#include <iomanip>
#include <iostream>

#include "bench_common.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::app {

namespace fs = std::filesystem;

namespace {

RigidTransform Grip(double x, double y, double z, double pitch_down = 0.0) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(pitch_down, Eigen::Vector3d::UnitY()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

// Setting a breakfast table: three trips from the counter (x = 1) to the island (x = -1), each
// picking an object with one hand, carrying it, placing it; a person of 1.75 m, walking speed,
// hand tremor.
void TableSetting(embody::ScriptedOperator& op) {
  op.Wait(0.5).Calibrate().Wait(0.3);
  const int hands[] = {1, 0, 1};
  for (int trip = 0; trip < 3; ++trip) {
    const int h = hands[trip];
    const double side = h == 1 ? -0.25 : 0.25;
    op.WalkTo(0.3, 0.2 * trip, 0.0).LookAt({1.0, 0.2 * trip + side, 0.85}, 0.6);
    op.Reach(h, Grip(0.95, 0.2 * trip + side, 0.95, 0.6), 1.2).Squeeze(h, 1.0, 0.4);
    op.Reach(h, Grip(0.7, 0.2 * trip + side, 1.1), 0.8);
    op.WalkTo(-0.3, 0.2 * trip, 3.14159).LookAt({-1.0, 0.2 * trip - side, 0.85}, 0.6);
    op.Reach(h, Grip(-0.95, 0.2 * trip - side, 0.95, 0.6), 1.2).Squeeze(h, 0.0, 0.4);
    op.Rest(h, 0.8);
  }
  op.Wait(0.5);
}

}  // namespace

int BenchEmbody(const BenchArgs& args, const fs::path& shared) {
  struct Subject {
    const char* name;
    fs::path urdf, profile;
  };
  const Subject subjects[] = {
      {"pr2", fs::path(DEIMOS_SOURCE_DIR) / "robots/pr2/pr2.urdf", fs::path(DEIMOS_SOURCE_DIR) / "profiles/pr2.json"},
      {"tiago_dual", shared / "robots/example-robot-data/robots/tiago_description/robots/tiago_dual.urdf",
       fs::path(DEIMOS_SOURCE_DIR) / "profiles/tiago_dual.json"},
  };
  struct Mode {
    const char* name;
    bool scaled;
  };
  const Mode modes[] = {{"1:1", false}, {"scaled", true}};
  if (!args.json) {
    std::cout << "deimos bench embody: per-frame mapping (base, torso, head, both arms by IK, grippers) on a "
                 "scripted table-setting session at 90 Hz\n"
                 "goal: p99 <= 0.5 ms per frame; attached = frames with the arm on the hand (not detached)\n\n"
              << std::left << std::setw(12) << "robot" << std::setw(8) << "arms" << std::right << std::setw(8) << "frames" << std::setw(10)
              << "p50 us" << std::setw(10) << "p99 us" << std::setw(10) << "max us" << std::setw(12) << "attached%"
              << std::setw(10) << "detaches" << "\n";
  }
  int failures = 0;
  for (const Subject& s : subjects) {
   for (const Mode& mode : modes) {
    model::UrdfLoadOptions options;
    options.resolve_resources = false;
    Diagnostics d;
    auto robot = model::LoadUrdfFile(s.urdf, options, d);
    if (!robot.ok()) {
      std::cerr << d.Format();
      ++failures;
      continue;
    }
    auto profile = embody::LoadProfile(s.profile, **robot);
    if (!profile.ok()) {
      std::cerr << profile.error().message << "\n";
      ++failures;
      continue;
    }
    embody::MappingOptions mapping_options;
    mapping_options.scaled_arms = mode.scaled;
    auto mapping = embody::BodyMapping::Create(*robot, *profile, mapping_options);
    if (!mapping.ok()) {
      std::cerr << mapping.error().message << "\n";
      ++failures;
      continue;
    }
    embody::ScriptedOperator op;
    TableSetting(op);
    std::vector<embody::OperatorInput> inputs;
    while (!op.done()) inputs.push_back(op.Next());
    embody::MappingState state = (*mapping)->MakeState();
    std::vector<double> times;
    int attached = 0, arm_frames = 0, detaches = 0;
    for (const auto& in : inputs) {
      const auto t0 = BenchClock::now();
      (*mapping)->Step(state, in);
      times.push_back(Seconds(BenchClock::now() - t0) * 1e6);
      for (const auto& a : state.last().arms) {
        attached += a.attached;
        ++arm_frames;
      }
      for (const auto& e : state.last().events) detaches += e.type == embody::EventType::kDetached;
    }
    const double pct = 100.0 * attached / std::max(1, arm_frames);
    if (args.json) {
      std::cout << Json{{"area", "embody"},  {"robot", s.name}, {"arms", mode.name},
                        {"frames", inputs.size()}, {"p50_us", Quantile(times, 0.5)},
                        {"p99_us", Quantile(times, 0.99)}, {"max_us", Quantile(times, 1.0)},
                        {"attached_pct", pct}, {"detaches", detaches}}
                       .dump()
                << std::endl;
    } else {
      std::cout << std::left << std::setw(12) << s.name << std::setw(8) << mode.name << std::right << std::setw(8)
                << inputs.size() << std::fixed
                << std::setprecision(1) << std::setw(10) << Quantile(times, 0.5) << std::setw(10)
                << Quantile(times, 0.99) << std::setw(10) << Quantile(times, 1.0) << std::setw(12) << pct
                << std::setw(10) << detaches << std::defaultfloat << std::endl;
    }
   }
  }
  return failures ? 1 : 0;
}

}  // namespace deimos::app
