#pragma once
// What the embody tests share: the two robots with hand-written profiles (the project's PR2
// and the shared TIAGo dual), their mappings, and a script runner that checks every frame is
// within the joint limits and the URDF's joint speeds.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <numbers>
#include <span>
#include <vector>

#include "deimos/common/testing.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/profile.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::embody::testing {

struct Body {
  const char* name;
  const char* urdf;     // absolute below the source dir, or below shared
  bool in_source;
  const char* profile;  // below the source dir
  Eigen::Vector3d reach;  // a point in front the right hand can bring the tool to (stage frame)
};

inline const Body kBodies[] = {
    {"pr2", "robots/pr2/pr2.urdf", true, "profiles/pr2.json", {0.7, -0.3, 1.0}},
    {"tiago_dual", "robots/example-robot-data/robots/tiago_description/robots/tiago_dual.urdf", false,
     "profiles/tiago_dual.json", {0.75, -0.3, 1.0}},  // the wrist where it is for the PR2's point
};

inline std::shared_ptr<const model::RobotModel> Robot(const Body& b) {
  const std::filesystem::path path = (b.in_source ? deimos::testing::SourceDir() : deimos::testing::SharedDir()) / b.urdf;
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto r = model::LoadUrdfFile(path, options, d);
  EXPECT_TRUE(r.ok()) << d.Format();
  return *r;
}

inline std::shared_ptr<const BodyMapping> Mapping(const Body& b, MappingOptions options = {}) {
  auto robot = Robot(b);
  auto profile = LoadProfile(deimos::testing::SourceDir() / b.profile, *robot);
  EXPECT_TRUE(profile.ok()) << profile.error().message;
  auto m = BodyMapping::Create(robot, *profile, options);
  EXPECT_TRUE(m.ok()) << m.error().message;
  return *m;
}

inline RigidTransform At(const Eigen::Vector3d& p) {
  RigidTransform X = RigidTransform::Identity();
  X.translation() = p;
  return X;
}

// The URDF velocity limit of DOF i (infinity when the URDF gives none).
inline double MaxSpeed(const model::RobotModel& robot, int i) {
  const double v = robot.joint(robot.dofs()[i].joint).limits.velocity;
  return v > 0 ? v : std::numeric_limits<double>::infinity();
}

// Runs a script; checks every frame stays within the joint limits and, after the first (which
// places the robot), moves no joint faster than its URDF velocity limit; returns every frame's
// output.
inline std::vector<BodyOutput> RunScript(const BodyMapping& m, ScriptedOperator& op, MappingState* state_out = nullptr,
                                  std::span<const Eigen::Vector3d> interest = {}) {
  MappingState state = m.MakeState();
  std::vector<BodyOutput> frames;
  op.Run([&](const OperatorInput& in) {
    m.Step(state, in, interest);
    const BodyOutput& out = state.last();
    for (int i = 0; i < m.robot().num_dofs(); ++i) {
      const model::Dof& d = m.robot().dofs()[i];
      if (d.bounded) {
        ASSERT_GE(out.q[i], d.lower) << d.name;
        ASSERT_LE(out.q[i], d.upper) << d.name;
      }
      if (frames.empty()) continue;
      const double dt = out.time - frames.back().time;
      double change = out.q[i] - frames.back().q[i];
      if (d.type == model::JointType::kContinuous) change = std::remainder(change, 2 * std::numbers::pi);
      ASSERT_LE(std::abs(change), MaxSpeed(m.robot(), i) * dt + 1e-9)
          << d.name << " at " << out.time << " s: faster than its URDF limit of " << MaxSpeed(m.robot(), i);
    }
    frames.push_back(out);
  });
  if (state_out) *state_out = std::move(state);
  return frames;
}

inline int Count(const std::vector<BodyOutput>& frames, EventType type, int arm = -2) {
  int n = 0;
  for (const auto& f : frames) {
    for (const auto& e : f.events) n += e.type == type && (arm == -2 || e.arm == arm);
  }
  return n;
}

}  // namespace deimos::embody::testing
