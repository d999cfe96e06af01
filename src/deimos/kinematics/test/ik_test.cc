// Chains and inverse kinematics on every shared robot: FK(IK(x)) = x within tolerance, every
// solution within limits, unreachable goals, continuous joints, streams, bad input.
#include <gtest/gtest.h>

#include <numbers>
#include <thread>

#include "deimos/common/random.h"
#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/common/testing_alloc.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/kinematics/ik.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::kinematics {
namespace {

namespace fs = std::filesystem;

std::shared_ptr<const model::RobotModel> Robot(int index) {
  static std::map<int, std::shared_ptr<const model::RobotModel>> cache;
  if (cache.count(index)) return cache[index];
  const fs::path shared = deimos::testing::SharedDir();
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto r = model::LoadUrdfFile(shared / deimos::testing::kSharedRobots[index].path, options, d);
  EXPECT_TRUE(r.ok()) << d.Format();
  return cache[index] = r.ok() ? *r : nullptr;
}

std::shared_ptr<const KinematicChain> Chain(const deimos::testing::SharedChain& c) {
  auto chain = KinematicChain::Create(Robot(c.robot), c.root, c.tip);
  EXPECT_TRUE(chain.ok()) << chain.error().message;
  return *chain;
}

std::vector<double> RandomQ(const KinematicChain& c, SplitMix64& rng, double continuous_range = std::numbers::pi) {
  std::vector<double> q(c.num_dofs());
  for (int i = 0; i < c.num_dofs(); ++i) {
    const ChainDof& d = c.dofs()[i];
    q[i] = d.bounded ? rng.Uniform(d.lower, d.upper) : rng.Uniform(-continuous_range, continuous_range);
  }
  return q;
}

void ExpectWithinLimits(const KinematicChain& c, std::span<const double> q) {
  for (int i = 0; i < c.num_dofs(); ++i) {
    const ChainDof& d = c.dofs()[i];
    if (!d.bounded) continue;
    EXPECT_GE(q[i], d.lower) << d.name;
    EXPECT_LE(q[i], d.upper) << d.name;
  }
}

// Position and orientation error of FK(q) against the goal, computed here, not by the solver.
std::pair<double, double> Residual(const KinematicChain& c, std::span<const double> q, const RigidTransform& goal) {
  RigidTransform X;
  c.ForwardKinematics(q, X);
  double p, r;
  PoseError(goal, X, p, r);
  return {p, r};
}

std::unique_ptr<IkSolver> Solver(const char* name, std::shared_ptr<const KinematicChain> chain) {
  auto s = MakeIkSolver(name, std::move(chain));
  EXPECT_TRUE(s.ok()) << s.error().message;
  return std::move(s).value();
}

IkOptions Deterministic() {
  IkOptions o;
  o.time_budget = 10.0;  // never the limit in tests: attempts are
  o.max_attempts = 300;
  return o;
}

// ---------------------------------------------------------------------------------------------

TEST(ChainTest, MatchesWholeTreeKinematicsAndFiniteDifferenceJacobian) {
  for (const auto& sc : deimos::testing::kSharedChains) {
    auto chain = Chain(sc);
    ASSERT_NE(chain, nullptr);
    const model::RobotModel& m = chain->model();
    KinematicsData data(m);
    SplitMix64 rng(9);
    std::vector<double> q_model(m.num_dofs(), 0.0), q(chain->num_dofs());
    for (int trial = 0; trial < 20; ++trial) {
      for (int i = 0; i < m.num_dofs(); ++i) {
        const model::Dof& d = m.dofs()[i];
        q_model[i] = d.bounded ? rng.Uniform(d.lower, d.upper) : rng.Uniform(-6, 6);
      }
      chain->FromModel(q_model, q);
      ForwardKinematics(m, data, q_model);
      const RigidTransform X_RT_tree = data.X_WL(chain->root_link()).inverse() * data.X_WL(chain->tip_link());
      RigidTransform X_RT;
      ChainJacobian J(6, chain->num_dofs());
      chain->ForwardKinematics(q, X_RT, &J);
      ASSERT_LT(MaxAbsDifference(X_RT, X_RT_tree), 1e-12) << sc.name;
      // Central differences of position and of the rotation (as a rotation vector).
      for (int k = 0; k < chain->num_dofs(); ++k) {
        const double h = 1e-6;
        std::vector<double> qp = q, qm = q;
        qp[k] += h;
        qm[k] -= h;
        RigidTransform Xp, Xm;
        chain->ForwardKinematics(qp, Xp);
        chain->ForwardKinematics(qm, Xm);
        const Eigen::Vector3d v = (Xp.translation() - Xm.translation()) / (2 * h);
        const Eigen::AngleAxisd dR(Eigen::Matrix3d(Xp.linear() * Xm.linear().transpose()));
        const Eigen::Vector3d w = dR.angle() * dR.axis() / (2 * h);
        EXPECT_LT((J.col(k).head<3>() - v).norm(), 1e-6) << sc.name << " dof " << k;
        EXPECT_LT((J.col(k).tail<3>() - w).norm(), 1e-6) << sc.name << " dof " << k;
      }
    }
  }
}

TEST(ChainTest, MimicJointsFollowTheirLeaderInsideAChain) {
  // The PR2's right finger tip: r_gripper_r_finger_joint and its tip joint mimic the left finger.
  auto chain = KinematicChain::Create(Robot(0), "r_gripper_palm_link", "r_gripper_r_finger_tip_link");
  ASSERT_TRUE(chain.ok()) << chain.error().message;
  ASSERT_EQ((*chain)->num_dofs(), 1);
  EXPECT_EQ((*chain)->dofs()[0].name, "r_gripper_l_finger_joint");
  RigidTransform X0, X1;
  ChainJacobian J(6, 1);
  (*chain)->ForwardKinematics(std::vector<double>{0.2}, X0, &J);
  (*chain)->ForwardKinematics(std::vector<double>{0.2 + 1e-7}, X1);
  EXPECT_LT((J.col(0).head<3>() - (X1.translation() - X0.translation()) / 1e-7).norm(), 1e-5);
  EXPECT_GT(J.col(0).norm(), 0.0);
  // KDL has no mimic joints: its solvers refuse this chain with a reason.
  auto kdl = MakeIkSolver("kdl", *chain);
  ASSERT_FALSE(kdl.ok());
  EXPECT_EQ(kdl.error().message,
            "the kdl solvers cannot solve pr2 r_gripper_palm_link -> r_gripper_r_finger_tip_link: joint "
            "'r_gripper_r_finger_joint' is a mimic joint");
}

TEST(ChainTest, BadChainsGiveClearErrors) {
  auto pr2 = Robot(0);
  EXPECT_EQ(KinematicChain::Create(pr2, "torso_lift_link", "hand").error().message, "robot 'pr2' has no link 'hand'");
  EXPECT_EQ(KinematicChain::Create(pr2, "r_wrist_roll_link", "torso_lift_link").error().message,
            "link 'torso_lift_link' is not below link 'r_wrist_roll_link' in robot 'pr2', so they do not bound a chain");
  EXPECT_EQ(KinematicChain::Create(pr2, "l_wrist_roll_link", "r_wrist_roll_link").error().code, ErrorCode::kInvalidInput);
  EXPECT_EQ(KinematicChain::Create(pr2, "base_footprint", "base_link").error().message,
            "the chain base_footprint -> base_link has no moving joint");
  EXPECT_EQ(MakeIkSolver("newton", Chain(deimos::testing::kSharedChains[0])).error().message,
            "unknown IK solver 'newton' (solvers: deimos, kdl, kdl-restarts)");
}

// ---------------------------------------------------------------------------------------------

class IkEveryChain : public ::testing::TestWithParam<deimos::testing::SharedChain> {};

TEST_P(IkEveryChain, SolvesRandomReachableTargetsWithinLimits) {
  auto chain = Chain(GetParam());
  ASSERT_NE(chain, nullptr);
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  SplitMix64 rng(11);
  const std::vector<double> seed = chain->MidLimits();
  IkOptions options = Deterministic();
  int converged = 0;
  const int kTargets = 200;
  for (int t = 0; t < kTargets; ++t) {
    RigidTransform goal;
    chain->ForwardKinematics(RandomQ(*chain, rng), goal);
    options.random_seed = t + 1;
    const IkResult r = solver->Solve(*data, goal, seed, options);
    ExpectWithinLimits(*chain, data->q());
    const auto [p, o] = Residual(*chain, data->q(), goal);
    if (r.status == IkStatus::kConverged) {
      ++converged;
      EXPECT_LE(p, 1e-5);
      EXPECT_LE(o, 1e-5);
      EXPECT_NEAR(r.position_error, p, 1e-12);
    }
  }
  EXPECT_EQ(converged, kTargets) << GetParam().name;
}

INSTANTIATE_TEST_SUITE_P(Shared, IkEveryChain, ::testing::ValuesIn(deimos::testing::kSharedChains),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(IkTest, ContinuousJointsOutsidePlusMinusPi) {
  auto chain = Chain(deimos::testing::kSharedChains[0]);  // PR2 right: forearm and wrist roll are continuous
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  SplitMix64 rng(5);
  for (int t = 0; t < 50; ++t) {
    std::vector<double> q_goal = RandomQ(*chain, rng, 9.0);  // continuous joints over +-9 rad
    RigidTransform goal;
    chain->ForwardKinematics(q_goal, goal);
    std::vector<double> seed = chain->MidLimits();
    for (int i = 0; i < chain->num_dofs(); ++i) {
      if (!chain->dofs()[i].bounded) seed[i] = (t % 2 ? 7.0 : -8.0);
    }
    const IkResult r = solver->Solve(*data, goal, seed, Deterministic());
    ASSERT_EQ(r.status, IkStatus::kConverged) << t;
    for (int i = 0; i < chain->num_dofs(); ++i) {
      if (chain->dofs()[i].bounded) continue;
      EXPECT_LE(std::abs(data->q()[i] - seed[i]), std::numbers::pi + 1e-12) << "the representative nearest the seed";
    }
  }
  // The reference clamps continuous joints to [-pi, pi]: it cannot even start from 7 rad.
  auto kdl = Solver("kdl", chain);
  auto kdl_data = kdl->MakeData();
  RigidTransform goal;
  chain->ForwardKinematics(chain->MidLimits(), goal);
  kdl->Solve(*kdl_data, goal, chain->MidLimits());
  ExpectWithinLimits(*chain, kdl_data->q());
}

TEST(IkTest, UnreachableGoalGivesBestEffortCloserThanTheSeed) {
  for (int c : {0, 3, 5}) {  // PR2 right, UR5, Kinova
    auto chain = Chain(deimos::testing::kSharedChains[c]);
    auto solver = Solver("deimos", chain);
    auto data = solver->MakeData();
    const std::vector<double> seed = chain->MidLimits();
    RigidTransform goal = RigidTransform::Identity();
    goal.translation() = Eigen::Vector3d(2.5, -1.0, 0.5);  // metres beyond any of these arms
    IkOptions options = Deterministic();
    options.max_attempts = 20;
    const IkResult r = solver->Solve(*data, goal, seed, options);
    EXPECT_EQ(r.status, IkStatus::kBestEffort);
    ExpectWithinLimits(*chain, data->q());
    const auto [p_seed, o_seed] = Residual(*chain, seed, goal);
    const auto [p, o] = Residual(*chain, data->q(), goal);
    EXPECT_LT(p * p + o * o, p_seed * p_seed + o_seed * o_seed) << chain->Describe();
    EXPECT_LT(p, p_seed) << "the arm reaches towards the goal";
  }
}

TEST(IkTest, BadInputGivesClearErrors) {
  auto chain = Chain(deimos::testing::kSharedChains[0]);
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  const RigidTransform goal = RigidTransform::Identity();
  try {
    solver->Solve(*data, goal, std::vector<double>(6, 0.0));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "IkSolver::Solve(): q_seed has size 6, expected 7 (the DOFs of pr2 torso_lift_link -> r_wrist_roll_link)");
  }
  RigidTransform nan_goal = goal;
  nan_goal.translation().x() = std::nan("");
  try {
    solver->Solve(*data, nan_goal, chain->MidLimits());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "IkSolver::Solve(): the goal pose is not finite");
  }
  std::vector<double> nan_seed = chain->MidLimits();
  nan_seed[2] = INFINITY;
  try {
    solver->Solve(*data, goal, nan_seed);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "IkSolver::Solve(): q_seed[2] (r_upper_arm_roll_joint) is not finite");
  }
  auto kdl = Solver("kdl", chain);
  EXPECT_THROW(kdl->Solve(*data, goal, chain->MidLimits()), std::invalid_argument);
}

TEST(IkTest, PositionOnlyGoals) {
  auto chain = Chain(deimos::testing::kSharedChains[2]);  // Panda
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  SplitMix64 rng(3);
  IkOptions options = Deterministic();
  options.orientation_weight = 0;
  for (int t = 0; t < 50; ++t) {
    RigidTransform goal;
    chain->ForwardKinematics(RandomQ(*chain, rng), goal);
    goal.linear() = RotationFromRpy(1, 2, 3);  // ignored
    const IkResult r = solver->Solve(*data, goal, chain->MidLimits(), options);
    ASSERT_EQ(r.status, IkStatus::kConverged);
    EXPECT_LE(Residual(*chain, data->q(), goal).first, 1e-5);
  }
}

TEST(IkTest, RestPostureIsPreferredInTheNullSpace) {
  auto chain = Chain(deimos::testing::kSharedChains[0]);  // 7 DOF: one redundant DOF
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  SplitMix64 rng(8);
  std::vector<double> rest = chain->MidLimits();
  rest[2] = -1.5;  // upper arm roll: elbow out
  int closer = 0;
  for (int t = 0; t < 30; ++t) {
    RigidTransform goal;
    chain->ForwardKinematics(RandomQ(*chain, rng), goal);
    IkOptions plain = Deterministic();
    ASSERT_EQ(solver->Solve(*data, goal, chain->MidLimits(), plain).status, IkStatus::kConverged);
    double d_plain = 0, d_rest = 0;
    for (int i = 0; i < 7; ++i) d_plain += std::pow(DofDifference(chain->dofs()[i], data->q()[i], rest[i]), 2);
    IkOptions with_rest = plain;
    with_rest.rest_posture = rest;
    ASSERT_EQ(solver->Solve(*data, goal, chain->MidLimits(), with_rest).status, IkStatus::kConverged);
    for (int i = 0; i < 7; ++i) d_rest += std::pow(DofDifference(chain->dofs()[i], data->q()[i], rest[i]), 2);
    closer += d_rest < d_plain - 1e-9;
  }
  EXPECT_GE(closer, 25) << "the rest posture pulls the solution towards it";
}

TEST(IkTest, MaxJointStepIsRespected) {
  auto chain = Chain(deimos::testing::kSharedChains[3]);  // UR5
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  SplitMix64 rng(4);
  IkOptions options = Deterministic();
  options.max_joint_step = 0.1;
  options.max_attempts = 5;
  const std::vector<double> seed = chain->MidLimits();
  for (int t = 0; t < 20; ++t) {
    RigidTransform goal;
    chain->ForwardKinematics(RandomQ(*chain, rng), goal);
    solver->Solve(*data, goal, seed, options);
    for (int i = 0; i < chain->num_dofs(); ++i) EXPECT_LE(std::abs(data->q()[i] - seed[i]), 0.1 + 1e-15);
  }
}

// A smooth joint-space path through reachable configurations, as `deimos bench ik` streams.
struct Path {
  std::vector<double> mid, amp, freq, phase;
  void At(double t, std::vector<double>& q) const {
    for (size_t i = 0; i < q.size(); ++i) q[i] = mid[i] + amp[i] * std::sin(2 * std::numbers::pi * freq[i] * t + phase[i]);
  }
};

Path MakePath(const KinematicChain& c, std::uint64_t seed) {
  Path p;
  SplitMix64 rng(seed);
  for (const ChainDof& d : c.dofs()) {
    p.mid.push_back(d.bounded ? 0.5 * (d.lower + d.upper) : 0.0);
    p.amp.push_back(d.bounded ? 0.4 * (d.upper - d.lower) : 2.0);
    p.freq.push_back(rng.Uniform(0.03, 0.12));
    p.phase.push_back(rng.Uniform(0, 2 * std::numbers::pi));
  }
  return p;
}

TEST(IkTest, TeleoperationTracksStreamsWithoutJumps) {
  // Non-redundant arms and the PR2's left arm track 20 s at 90 Hz: every frame converged, no
  // joint moves more than 0.2 rad between frames. (The redundant arms also converge on every
  // frame but can still flip, see docs/benchmarks.md; at the robot's speed they do not, see below.)
  for (int c : {1, 3, 5}) {
    auto chain = Chain(deimos::testing::kSharedChains[c]);
    auto solver = Solver("deimos", chain);
    auto data = solver->MakeData();
    const Path path = MakePath(*chain, 77);
    std::vector<double> q_true(chain->num_dofs()), previous(chain->num_dofs());
    path.At(0, previous);
    IkOptions options;
    options.teleoperation = true;
    options.time_budget = 1.0;
    double max_jump = 0;
    for (int f = 1; f <= 20 * 90; ++f) {
      path.At(f / 90.0, q_true);
      RigidTransform goal;
      chain->ForwardKinematics(q_true, goal);
      const IkResult r = solver->Solve(*data, goal, previous, options);
      ASSERT_EQ(r.status, IkStatus::kConverged) << chain->Describe() << " frame " << f;
      ExpectWithinLimits(*chain, data->q());
      for (int i = 0; i < chain->num_dofs(); ++i) {
        max_jump = std::max(max_jump, std::abs(DofDifference(chain->dofs()[i], data->q()[i], previous[i])));
      }
      std::copy(data->q().begin(), data->q().end(), previous.begin());
    }
    EXPECT_LE(max_jump, 0.2) << chain->Describe();
  }
}

TEST(IkTest, AtTheRobotsSpeedAStreamNeverJumpsItReconfigures) {
  // The redundant arms that flip on the stream above (PR2 right, Panda, TIAGo left), on the same
  // kind of path slowed to half their URDF speeds, with every joint held to its URDF speed: no
  // frame moves a joint further than its speed allows, every frame off the goal says it is on the
  // way to another configuration, and most of the stream is on the goal.
  for (int c : {0, 2, 6}) {
    auto chain = Chain(deimos::testing::kSharedChains[c]);
    auto solver = Solver("deimos", chain);
    auto data = solver->MakeData();
    const int n = chain->num_dofs();
    Path path = MakePath(*chain, 77);
    IkOptions options;
    options.teleoperation = true;
    options.time_budget = 1.0;
    options.max_attempts = 40;
    double slow = 1;
    for (int i = 0; i < n; ++i) {
      const model::Dof& dof = chain->model().dofs()[chain->dofs()[i].model_dof];
      const double v = chain->model().joint(dof.joint).limits.velocity;
      ASSERT_GT(v, 0) << chain->dofs()[i].name;
      options.max_step_per_dof.push_back(v / 90.0);
      slow = std::max(slow, path.amp[i] * 2 * std::numbers::pi * path.freq[i] / (0.5 * v));
    }
    for (double& f : path.freq) f /= slow;
    std::vector<double> q_true(n), previous(n);
    path.At(0, previous);
    int converged = 0, reconfiguring = 0;
    const int frames = 20 * 90;
    for (int f = 1; f <= frames; ++f) {
      path.At(f / 90.0, q_true);
      RigidTransform goal;
      chain->ForwardKinematics(q_true, goal);
      const IkResult r = solver->Solve(*data, goal, previous, options);
      ExpectWithinLimits(*chain, data->q());
      for (int i = 0; i < n; ++i) {
        ASSERT_LE(std::abs(DofDifference(chain->dofs()[i], data->q()[i], previous[i])), options.max_step_per_dof[i] * (1 + 1e-9))
            << chain->Describe() << " frame " << f << " " << chain->dofs()[i].name;
      }
      if (r.status != IkStatus::kConverged) {
        ASSERT_TRUE(r.reconfiguring) << chain->Describe() << " frame " << f;
      }
      converged += r.status == IkStatus::kConverged;
      reconfiguring += r.reconfiguring;
      std::copy(data->q().begin(), data->q().end(), previous.begin());
    }
    EXPECT_GE(converged, 0.75 * frames) << chain->Describe();
    if (c == 2) {
      EXPECT_GT(reconfiguring, 0) << "the Panda's stream needs another configuration at least once";
    }
  }
}

TEST(IkTest, AStepBoundOfTheWrongSizeIsAClearError) {
  auto chain = Chain(deimos::testing::kSharedChains[3]);  // UR5
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  IkOptions options;
  options.teleoperation = true;
  options.max_step_per_dof = {0.1, 0.1};
  RigidTransform goal;
  chain->ForwardKinematics(chain->MidLimits(), goal);
  try {
    solver->Solve(*data, goal, chain->MidLimits(), options);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_step_per_dof has size 2, expected 6"), std::string::npos) << e.what();
  }
}

TEST(IkTest, SolvesDoNotAllocate) {
  auto chain = Chain(deimos::testing::kSharedChains[0]);
  auto solver = Solver("deimos", chain);
  auto data = solver->MakeData();
  SplitMix64 rng(6);
  std::vector<RigidTransform> goals(20);
  for (auto& g : goals) chain->ForwardKinematics(RandomQ(*chain, rng), g);
  const std::vector<double> seed = chain->MidLimits();
  IkOptions options = Deterministic();
  IkOptions tracking = options;
  tracking.teleoperation = true;
  IkOptions rest = options;
  rest.rest_posture = seed;
  IkOptions bounded = tracking;
  bounded.max_step_per_dof.assign(seed.size(), 0.02);
  const std::size_t before = deimos::testing::AllocationCount();
  for (const auto& g : goals) {
    solver->Solve(*data, g, seed, options);
    solver->Solve(*data, g, seed, tracking);
    solver->Solve(*data, g, seed, rest);
    solver->Solve(*data, g, data->q(), bounded);
  }
  EXPECT_EQ(deimos::testing::AllocationCount(), before);
}

TEST(IkTest, DeterministicAndThreadSafe) {
  auto chain = Chain(deimos::testing::kSharedChains[6]);  // TIAGo left
  auto solver = Solver("deimos", chain);
  SplitMix64 rng(12);
  std::vector<RigidTransform> goals(40);
  for (auto& g : goals) chain->ForwardKinematics(RandomQ(*chain, rng), g);
  auto solve_all = [&](std::vector<std::vector<double>>& out) {
    auto data = solver->MakeData();
    for (size_t t = 0; t < goals.size(); ++t) {
      IkOptions o = Deterministic();
      o.random_seed = t + 1;
      solver->Solve(*data, goals[t], chain->MidLimits(), o);
      out.emplace_back(data->q().begin(), data->q().end());
    }
  };
  std::vector<std::vector<double>> sequential, a, b;
  solve_all(sequential);
  std::thread ta([&] { solve_all(a); });
  std::thread tb([&] { solve_all(b); });
  ta.join();
  tb.join();
  EXPECT_EQ(a, sequential);
  EXPECT_EQ(b, sequential);
}

TEST(IkTest, KdlBaselineBehavesAsTheReference) {
  // The 2020 reference: 65.1 % on 10,000 PR2 right-arm targets (issue 3). On 300 targets the
  // rate must be in the same range, and every answer within the (narrowed) limits.
  auto chain = Chain(deimos::testing::kSharedChains[0]);
  auto kdl = Solver("kdl", chain);
  auto data = kdl->MakeData();
  SplitMix64 rng(2024);
  int converged = 0;
  for (int t = 0; t < 300; ++t) {
    RigidTransform goal;
    chain->ForwardKinematics(RandomQ(*chain, rng), goal);
    const IkResult r = kdl->Solve(*data, goal, chain->MidLimits());
    ExpectWithinLimits(*chain, data->q());
    for (int i = 0; i < chain->num_dofs(); ++i) {
      if (!chain->dofs()[i].bounded) {
        EXPECT_LE(std::abs(data->q()[i]), std::numbers::pi);
      }
    }
    converged += r.status == IkStatus::kConverged;
  }
  EXPECT_GT(converged, 0.55 * 300);
  EXPECT_LT(converged, 0.75 * 300);
}

}  // namespace
}  // namespace deimos::kinematics
