// deimos bench ik: our solver beside KDL's NR_JL (the 2020 reference) on the same targets.
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <numbers>

#include "bench_common.h"
#include "deimos/common/random.h"
#include "deimos/common/test_robots.h"
#include "deimos/kinematics/ik.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::app {

namespace fs = std::filesystem;
using kinematics::IkOptions;
using kinematics::IkSolver;
using kinematics::KinematicChain;

namespace {

constexpr double kTolerance = 1e-5;  // m and rad, as the issue defines success
constexpr double kJump = 0.2;        // rad: a jump a person feels
constexpr double kRate = 90.0;       // Hz
// Stream motion: each joint swings over 80 % of its range (continuous joints +-2 rad) at
// 0.03-0.12 Hz. With this path KDL NR_JL solves 87-90 % of the PR2's stream frames, close to
// the 91.6 % measured for the reference in issue 3, so the two are comparably hard.
constexpr double kAmplitude = 0.4;

struct Stats {
  std::string chain, solver, test;
  int samples = 0, successes = 0;
  std::vector<double> times_us;
  double max_jump = 0;
  int jumps = 0;
  int over_speed = 0;     // frames with a joint faster than its URDF velocity limit
  int reconfiguring = 0;  // frames on the way to another configuration (bounded speed)
};

// Per DOF of the chain, its URDF velocity limit times the frame time (infinity: none given).
std::vector<double> FrameSteps(const KinematicChain& c) {
  std::vector<double> steps;
  for (const kinematics::ChainDof& d : c.dofs()) {
    const double v = c.model().joint(c.model().dofs()[d.model_dof].joint).limits.velocity;
    steps.push_back(v > 0 ? v / kRate : std::numeric_limits<double>::infinity());
  }
  return steps;
}

bool WithinLimits(const KinematicChain& c, std::span<const double> q) {
  for (int i = 0; i < c.num_dofs(); ++i) {
    const kinematics::ChainDof& d = c.dofs()[i];
    if (d.bounded && (q[i] < d.lower || q[i] > d.upper)) return false;
  }
  return true;
}

// Success as the issue defines it, checked independently of the solver's own claim.
bool Success(const KinematicChain& c, std::span<const double> q, const RigidTransform& goal) {
  RigidTransform X;
  c.ForwardKinematics(q, X);
  double p, r;
  kinematics::PoseError(goal, X, p, r);
  return WithinLimits(c, q) && p <= kTolerance && r <= kTolerance;
}

std::vector<double> RandomQ(const KinematicChain& c, SplitMix64& rng) {
  std::vector<double> q(c.num_dofs());
  for (int i = 0; i < c.num_dofs(); ++i) {
    const kinematics::ChainDof& d = c.dofs()[i];
    q[i] = d.bounded ? rng.Uniform(d.lower, d.upper) : rng.Uniform(-std::numbers::pi, std::numbers::pi);
  }
  return q;
}

Stats RandomTargets(const KinematicChain& c, const IkSolver& solver, int count, const std::string& name) {
  Stats s;
  s.chain = name;
  s.solver = solver.name();
  s.test = "random";
  auto data = solver.MakeData();
  SplitMix64 rng(2024);
  const std::vector<double> seed = c.MidLimits();
  IkOptions options;  // 5 ms budget, 1e-5 tolerances
  for (int t = 0; t < count; ++t) {
    const std::vector<double> q_true = RandomQ(c, rng);
    RigidTransform goal;
    c.ForwardKinematics(q_true, goal);
    options.random_seed = static_cast<std::uint64_t>(t) + 1;
    const auto result = solver.Solve(*data, goal, seed, options);
    s.times_us.push_back(result.time * 1e6);
    ++s.samples;
    s.successes += Success(c, data->q(), goal);
  }
  return s;
}

// 60 s of smooth random joint motion (sinusoids reaching close to the limits), target = FK of
// each 90 Hz sample, seed = the previous solution. At the robot's speed the path is slowed down
// to half the URDF velocity limits and the solver may move no joint faster than its limit
// (IkOptions::max_step_per_dof).
Stats Stream(const KinematicChain& c, const IkSolver& solver, double seconds, const std::string& name,
             bool robot_speed, std::ostream* trace) {
  Stats s;
  s.chain = name;
  s.solver = solver.name();
  s.test = robot_speed ? "speed" : "stream";
  const int n = c.num_dofs();
  SplitMix64 rng(77);
  std::vector<double> mid(n), amp(n), freq(n), phase(n);
  for (int i = 0; i < n; ++i) {
    const kinematics::ChainDof& d = c.dofs()[i];
    mid[i] = d.bounded ? 0.5 * (d.lower + d.upper) : 0.0;
    amp[i] = d.bounded ? kAmplitude * (d.upper - d.lower) : 2.0;
    freq[i] = rng.Uniform(0.03, 0.12);
    phase[i] = rng.Uniform(0, 2 * std::numbers::pi);
  }
  const std::vector<double> frame_steps = FrameSteps(c);
  if (robot_speed) {
    // The path itself within the robot's speeds: slowed down until no joint of it moves faster
    // than half its URDF limit (the other half is for the solver's own motion).
    double slow = 1;
    for (int i = 0; i < n; ++i) slow = std::max(slow, amp[i] * 2 * std::numbers::pi * freq[i] / kRate / (0.5 * frame_steps[i]));
    for (int i = 0; i < n; ++i) freq[i] /= slow;
  }
  auto sample = [&](double t, std::vector<double>& q) {
    for (int i = 0; i < n; ++i) q[i] = mid[i] + amp[i] * std::sin(2 * std::numbers::pi * freq[i] * t + phase[i]);
  };
  auto data = solver.MakeData();
  std::vector<double> q_true(n), previous(n);
  sample(0, previous);
  IkOptions options;
  options.teleoperation = true;
  if (robot_speed) options.max_step_per_dof = frame_steps;
  const int frames = static_cast<int>(seconds * kRate);
  for (int f = 1; f <= frames; ++f) {
    sample(f / kRate, q_true);
    RigidTransform goal;
    c.ForwardKinematics(q_true, goal);
    const auto result = solver.Solve(*data, goal, previous, options);
    s.times_us.push_back(result.time * 1e6);
    ++s.samples;
    s.successes += Success(c, data->q(), goal);
    double jump = 0;
    bool over_speed = false;
    for (int i = 0; i < n; ++i) {
      const double d = std::abs(kinematics::DofDifference(c.dofs()[i], data->q()[i], previous[i]));
      jump = std::max(jump, d);
      over_speed |= d > frame_steps[i] * (1 + 1e-9);
    }
    s.max_jump = std::max(s.max_jump, jump);
    s.over_speed += over_speed;
    s.reconfiguring += result.reconfiguring;
    if (trace) {
      *trace << name << "," << s.solver << (robot_speed ? "-speed" : "") << "," << f << "," << (result.status == kinematics::IkStatus::kConverged)
             << "," << jump;
      for (int i = 0; i < n; ++i) *trace << "," << data->q()[i];
      for (int i = 0; i < n; ++i) *trace << "," << q_true[i];
      *trace << "\n";
    }
    s.jumps += jump > kJump;
    std::copy(data->q().begin(), data->q().end(), previous.begin());
  }
  return s;
}

void Print(const Stats& s, bool json) {
  const double pct = 100.0 * s.successes / std::max(1, s.samples);
  if (json) {
    Json j{{"area", "ik"},
           {"chain", s.chain},
           {"solver", s.solver},
           {"test", s.test},
           {"samples", s.samples},
           {"success_pct", pct},
           {"mean_us", Mean(s.times_us)},
           {"median_us", Quantile(s.times_us, 0.5)},
           {"p99_us", Quantile(s.times_us, 0.99)}};
    if (s.test != "random") {
      j["max_jump_rad"] = s.max_jump;
      j["jumps_over_0_2"] = s.jumps;
      j["over_speed_frames"] = s.over_speed;
      j["reconfiguring_frames"] = s.reconfiguring;
    }
    std::cout << j.dump() << std::endl;
    return;
  }
  std::cout << std::left << std::setw(13) << s.chain << std::setw(14) << s.solver << std::setw(8) << s.test
            << std::right << std::fixed << std::setprecision(2) << std::setw(9) << pct << std::setprecision(1)
            << std::setw(10) << Mean(s.times_us) << std::setw(10) << Quantile(s.times_us, 0.5) << std::setw(10)
            << Quantile(s.times_us, 0.99);
  if (s.test != "random") {
    std::cout << std::setprecision(3) << std::setw(10) << s.max_jump << std::setw(7) << s.jumps << std::setw(8)
              << s.over_speed << std::setw(8) << s.reconfiguring;
  }
  std::cout << std::defaultfloat << std::endl;
}

}  // namespace

int BenchIk(const BenchArgs& args, const fs::path& shared) {
  const int targets = args.targets > 0 ? args.targets : 10000;
  const double seconds = args.seconds > 0 ? args.seconds : 60.0;
  if (!args.json) {
    std::cout << "deimos bench ik: " << targets << " random reachable targets per chain (seed at mid-limits), and a "
              << seconds << " s stream at 90 Hz (seed = previous solution)\n"
              << "success = within limits, position and rotation error <= 1e-5; budget 5 ms; times in us; "
                 "jump = largest joint change between frames, rad; over v = frames with a joint faster than its URDF limit; "
                 "speed = the stream with every joint held to its URDF speed (reconf = frames on the way to another "
                 "configuration)\n\n"
              << std::left << std::setw(13) << "chain" << std::setw(14) << "solver" << std::setw(8) << "test"
              << std::right << std::setw(9) << "success%" << std::setw(10) << "mean" << std::setw(10) << "median"
              << std::setw(10) << "p99" << std::setw(10) << "max jump" << std::setw(7) << ">0.2" << std::setw(8)
              << "over v" << std::setw(8) << "reconf" << std::endl;
  }
  std::map<int, std::shared_ptr<const model::RobotModel>> robots;
  int failures = 0;
  std::ofstream trace;
  if (!args.trace.empty()) {
    trace.open(args.trace);
    if (!trace) {
      std::cerr << "deimos bench ik: cannot write " << args.trace.string() << "\n";
      return 1;
    }
  }
  for (const testing::SharedChain& sc : testing::kSharedChains) {
    if (!args.only.empty() && std::find(args.only.begin(), args.only.end(), sc.name) == args.only.end()) continue;
    if (!robots.count(sc.robot)) {
      model::UrdfLoadOptions options;
      options.package_path = {shared / "robots"};
      options.resolve_resources = false;
      Diagnostics d;
      auto r = model::LoadUrdfFile(shared / testing::kSharedRobots[sc.robot].path, options, d);
      if (!r.ok()) {
        std::cerr << d.Format();
        ++failures;
        continue;
      }
      robots[sc.robot] = *r;
    }
    auto chain = KinematicChain::Create(robots[sc.robot], sc.root, sc.tip);
    if (!chain.ok()) {
      std::cerr << "deimos bench ik: " << chain.error().message << "\n";
      ++failures;
      continue;
    }
    for (const std::string& name : kinematics::IkSolverNames()) {
      if (!args.solvers.empty() && std::find(args.solvers.begin(), args.solvers.end(), name) == args.solvers.end()) {
        continue;
      }
      auto solver = kinematics::MakeIkSolver(name, *chain);
      if (!solver.ok()) {
        std::cerr << "deimos bench ik: " << solver.error().message << "\n";
        continue;
      }
      Print(RandomTargets(**chain, **solver, targets, sc.name), args.json);
      std::ostream* to = trace.is_open() ? &trace : nullptr;
      if (name != "kdl-restarts") Print(Stream(**chain, **solver, seconds, sc.name, false, to), args.json);
      if (name == "deimos") Print(Stream(**chain, **solver, seconds, sc.name, true, to), args.json);
    }
  }
  return failures ? 1 : 0;
}

}  // namespace deimos::app
