// The body mapping driven by a scripted operator, the same assertions for the project's PR2 and
// TIAGo dual (nothing robot-specific in the code), plus profile errors pinned.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <limits>
#include <numbers>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/common/testing_alloc.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/profile_guess.h"
#include "deimos/embody/script.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::embody {
namespace {

namespace fs = std::filesystem;

struct Body {
  const char* name;
  const char* urdf;     // absolute below the source dir, or below shared
  bool in_source;
  const char* profile;  // below the source dir
  Eigen::Vector3d reach;  // a point in front the right hand can bring the tool to (stage frame)
};

const Body kBodies[] = {
    {"pr2", "robots/pr2/pr2.urdf", true, "profiles/pr2.json", {0.7, -0.3, 1.0}},
    {"tiago_dual", "robots/example-robot-data/robots/tiago_description/robots/tiago_dual.urdf", false,
     "profiles/tiago_dual.json", {0.75, -0.3, 1.0}},  // the wrist where it is for the PR2's point
};

std::shared_ptr<const model::RobotModel> Robot(const Body& b) {
  const fs::path path = (b.in_source ? deimos::testing::SourceDir() : deimos::testing::SharedDir()) / b.urdf;
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto r = model::LoadUrdfFile(path, options, d);
  EXPECT_TRUE(r.ok()) << d.Format();
  return *r;
}

std::shared_ptr<const BodyMapping> Mapping(const Body& b, MappingOptions options = {}) {
  auto robot = Robot(b);
  auto profile = LoadProfile(deimos::testing::SourceDir() / b.profile, *robot);
  EXPECT_TRUE(profile.ok()) << profile.error().message;
  auto m = BodyMapping::Create(robot, *profile, options);
  EXPECT_TRUE(m.ok()) << m.error().message;
  return *m;
}

RigidTransform At(const Eigen::Vector3d& p) {
  RigidTransform X = RigidTransform::Identity();
  X.translation() = p;
  return X;
}

// The URDF velocity limit of DOF i (infinity when the URDF gives none).
double MaxSpeed(const model::RobotModel& robot, int i) {
  const double v = robot.joint(robot.dofs()[i].joint).limits.velocity;
  return v > 0 ? v : std::numeric_limits<double>::infinity();
}

// Runs a script; checks every frame stays within the joint limits and, after the first (which
// places the robot), moves no joint faster than its URDF velocity limit; returns every frame's
// output.
std::vector<BodyOutput> RunScript(const BodyMapping& m, ScriptedOperator& op, MappingState* state_out = nullptr,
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

int Count(const std::vector<BodyOutput>& frames, EventType type, int arm = -2) {
  int n = 0;
  for (const auto& f : frames) {
    for (const auto& e : f.events) n += e.type == type && (arm == -2 || e.arm == arm);
  }
  return n;
}

class EmbodyTest : public ::testing::TestWithParam<Body> {};

TEST_P(EmbodyTest, WalkingMovesTheBase) {
  auto m = Mapping(GetParam());
  ScriptedOperator op;
  op.Wait(0.2).WalkTo(1.5, -0.5, 0.8).Wait(1.5);
  const auto frames = RunScript(*m, op);
  const RigidTransform& X_WB = frames.back().X_WB;
  EXPECT_NEAR(X_WB.translation().x(), 1.5, 0.2);
  EXPECT_NEAR(X_WB.translation().y(), -0.5, 0.2);
  EXPECT_NEAR(std::atan2(X_WB.linear()(1, 0), X_WB.linear()(0, 0)), 0.8, 0.05);
  EXPECT_NEAR(X_WB.translation().z(), 0.0, 1e-12) << "the base stays on the floor";
}

TEST_P(EmbodyTest, CrouchingAndStandingMoveTheTorsoWithinLimitsWithoutJitter) {
  auto m = Mapping(GetParam());
  const model::Dof& torso = m->robot().dofs()[m->profile().torso_dof];
  ScriptedOperator op;
  // The torso is as fast as the profile's comfort and the URDF allow (the PR2's 13 mm/s: 25 s
  // over its range), so each posture is held long enough for it to arrive.
  const double speed = std::min(m->profile().comfort.torso_max_speed, MaxSpeed(m->robot(), m->profile().torso_dof));
  const double travel = (torso.upper - torso.lower) / speed + 3.0;
  op.Wait(3.0).Crouch(0.9, 1.5).Wait(travel).Crouch(2.3, 1.5).Wait(travel).Crouch(0.936 * 1.75, 1.0).Wait(travel);
  const auto frames = RunScript(*m, op);
  const int t = m->profile().torso_dof;
  // The first 3 s are a person standing still with a trembling head: the torso does not move.
  for (size_t f = 1; f < 270; ++f) ASSERT_EQ(frames[f].q[t], frames[0].q[t]) << "jitter at frame " << f;
  double lowest = 1e9, highest = -1e9;
  for (size_t f = 1; f < frames.size(); ++f) {
    lowest = std::min(lowest, frames[f].q[t]);
    highest = std::max(highest, frames[f].q[t]);
    EXPECT_LE(std::abs(frames[f].q[t] - frames[f - 1].q[t]), speed / 90.0 + 1e-9) << "torso speed is bounded";
  }
  EXPECT_NEAR(lowest, torso.lower, 1e-6) << "crouching lowers the torso to its limit";
  EXPECT_NEAR(highest, torso.upper, 1e-6) << "standing tall raises it to its limit";
  // Back at the person's height, the robot's eyes settle within the deadband of theirs.
  kinematics::KinematicsData fk(m->robot());
  kinematics::ForwardKinematics(m->robot(), fk, frames.back().q, frames.back().X_WB);
  const double eye = fk.X_WL(m->profile().eye_link).translation().z();
  if (torso.lower < frames.back().q[t] && frames.back().q[t] < torso.upper) {
    EXPECT_NEAR(eye, 0.936 * 1.75, m->profile().comfort.torso_deadband + 0.02);
  }
}

TEST_P(EmbodyTest, ReachingConvergesAndReachingTooFarDetachesAndComesBack) {
  auto m = Mapping(GetParam());
  ScriptedOperator op;
  const Eigen::Vector3d p = GetParam().reach;
  op.Wait(0.3).Reach(1, At(p), 1.2).Wait(0.5);
  op.Reach(1, At(p + Eigen::Vector3d(1.2, 0, 0)), 1.0).Wait(0.5).Reach(1, At(p), 1.0).Wait(0.5);
  const auto frames = RunScript(*m, op);
  // After the first reach (frame at 2.0 s): attached and converged.
  const BodyOutput& at_target = frames[static_cast<size_t>(2.0 * 90) - 1];
  EXPECT_TRUE(at_target.arms[0].attached);
  EXPECT_LT(at_target.arms[0].position_error, 1e-4);
  EXPECT_LT((at_target.arms[0].X_WC_target.translation() - p).norm(), 0.01);
  // Too far: detached (once), with a haptic pulse; back: reattached. (Before the first reach the
  // person's resting hand may be out of the robot's reach: the PR2's arm cannot fold that close.)
  const std::vector<BodyOutput> after(frames.begin() + 2 * 90, frames.end());
  EXPECT_EQ(Count(after, EventType::kDetached, 0), 1);
  for (const auto& f : after) {
    for (const auto& e : f.events) {
      if (e.type == EventType::kDetached) {
        EXPECT_EQ(e.reason, DetachReason::kBeyondReach) << ToString(e.reason);
      }
    }
  }
  EXPECT_EQ(Count(after, EventType::kReattached, 0), 1);
  EXPECT_TRUE(frames.back().arms[0].attached);
  EXPECT_LT(frames.back().arms[0].position_error, 1e-4);
  bool haptic = false;
  for (const auto& f : frames) {
    for (const auto& h : f.haptics) haptic = haptic || h.hand == 1;
  }
  EXPECT_TRUE(haptic);
}

// The reach model (ReachModel): the PR2's long arm cannot fold to a hand resting in front of
// the hips, which no one means as a reach.
TEST(ReachModelTest, AHandRestingWhereTheArmCannotFoldStaysAttachedAtTheNearestPose) {
  MappingOptions strict;
  strict.reach = ReachModel::kStrict;
  auto reference = Mapping(kBodies[0], strict);
  auto nearest = Mapping(kBodies[0]);
  ScriptedOperator a, b;
  a.Wait(2.0);
  b.Wait(2.0);
  const auto by_reference = RunScript(*reference, a);
  const auto by_nearest = RunScript(*nearest, b);
  const double follow = nearest->profile().comfort.follow_position;
  const ArmOutput& strict_arm = by_reference.back().arms[0];
  EXPECT_FALSE(strict_arm.attached) << "the 2020 reference detaches a resting hand";
  EXPECT_EQ(strict_arm.reason, DetachReason::kOffTheArm) << ToString(strict_arm.reason);
  EXPECT_EQ(Count(by_reference, EventType::kDetached, 0), 1);
  const ArmOutput& arm = by_nearest.back().arms[0];
  EXPECT_TRUE(arm.attached);
  EXPECT_EQ(Count(by_nearest, EventType::kDetached), 0);
  EXPECT_GT(arm.position_error, 0.05) << "the hand is truly out of reach here";
  EXPECT_LT(arm.position_error, follow);
  // What is reported is what the robot does: the tool centre of the commanded configuration
  // is that far from the hand.
  kinematics::KinematicsData fk(nearest->robot());
  kinematics::ForwardKinematics(nearest->robot(), fk, by_nearest.back().q, by_nearest.back().X_WB);
  const RigidTransform X_WC = fk.X_WL(nearest->chain(0).tip_link()) * nearest->profile().arms[0].X_TC;
  EXPECT_NEAR((X_WC.translation() - arm.X_WC_target.translation()).norm(), arm.position_error, 1e-6);
}

TEST(ReachModelTest, NearAnObjectTheArmMustTrulyBeOnTheHand) {
  auto m = Mapping(kBodies[0]);
  ScriptedOperator op;
  op.Wait(2.0);
  // Something to grasp right at the resting right hand, where the arm cannot get.
  const std::vector<Eigen::Vector3d> interest{ScriptedOperator::RestHand(op.person(), 1).translation() +
                                              Eigen::Vector3d(0.05, 0, 0)};
  const auto frames = RunScript(*m, op, nullptr, interest);
  const ArmOutput& arm = frames.back().arms[0];
  EXPECT_TRUE(arm.near_object);
  EXPECT_FALSE(arm.attached);
  EXPECT_EQ(arm.reason, DetachReason::kNearObject) << ToString(arm.reason);
  EXPECT_EQ(Count(frames, EventType::kDetached, 0), 1);
  EXPECT_FALSE(frames.back().arms[1].near_object) << "the left hand is 0.4 m from it";
  for (const auto& f : frames) {
    for (const auto& e : f.events) {
      if (e.type != EventType::kDetached) continue;
      EXPECT_EQ(e.reason, DetachReason::kNearObject);
      EXPECT_GT(e.value, m->profile().comfort.detach_position) << "the event says how far off the tool was";
    }
  }
}

// The closest any part of arm `a` (its polyline through the moving joints to the tool centre)
// comes to `x` over `frames`.
double ClosestApproach(const BodyMapping& m, int a, const std::vector<BodyOutput>& frames, const Eigen::Vector3d& x) {
  const kinematics::KinematicChain& chain = m.chain(a);
  kinematics::KinematicsData fk(m.robot());
  std::vector<double> q(chain.num_dofs());
  std::vector<Eigen::Vector3d> p(chain.segments().size() + 1);
  double closest = 1e9;
  for (const BodyOutput& f : frames) {
    kinematics::ForwardKinematics(m.robot(), fk, f.q, f.X_WB);
    const RigidTransform& X_WR = fk.X_WL(chain.root_link());
    chain.FromModel(f.q, q);
    RigidTransform X_RT;
    chain.ForwardKinematics(q, X_RT, nullptr, p);
    p.back() = (X_RT * m.profile().arms[a].X_TC).translation();
    for (size_t j = 0; j + 1 < p.size(); ++j) {
      const Eigen::Vector3d u = X_WR * p[j], v = X_WR * p[j + 1];
      const double t = std::clamp((x - u).dot(v - u) / std::max(1e-12, (v - u).squaredNorm()), 0.0, 1.0);
      closest = std::min(closest, (u + t * (v - u) - x).norm());
    }
  }
  return closest;
}

TEST(ReachModelTest, ARefoldNeverSweepsTheArmThroughSomethingToGrasp) {
  // After a reset the PR2's right arm comes back from rest on a branch that stops 16 cm short
  // of the hand, attached (nothing to grasp there); another configuration reaches the hand, and
  // after a while the arm refolds there, swinging its elbow out and up. With a cup standing in
  // that swing (away from the hand, so not what the person reaches for) it does not refold: it
  // stays short of the hand, where the person sees its ghost.
  auto m = Mapping(kBodies[0]);
  const Eigen::Vector3d hand = kBodies[0].reach, cup(0.339, -0.562, 1.042);
  ASSERT_GT((cup - hand).norm(), m->profile().comfort.near_object);
  auto after_rest = [&](std::span<const Eigen::Vector3d> interest) {  // the frames once back at rest
    ScriptedOperator op;
    op.Wait(0.2).Reach(1, At(hand), 1.0).Wait(0.2).ResetArms().Wait(6.0);
    std::vector<BodyOutput> frames = RunScript(*m, op, nullptr, interest);
    std::vector<double> q(m->chain(0).num_dofs());
    auto at_rest = std::find_if(frames.begin() + 150, frames.end(), [&](const BodyOutput& f) {
      m->chain(0).FromModel(f.q, q);
      return q == m->profile().arms[0].rest;
    });
    EXPECT_NE(at_rest, frames.end());
    return std::vector<BodyOutput>(at_rest, frames.end());
  };
  const auto free = after_rest({});
  EXPECT_TRUE(free.back().arms[0].attached);
  EXPECT_LT(free.back().arms[0].position_error, 1e-3) << "with nothing in the way the arm refolds onto the hand";
  ASSERT_LT(ClosestApproach(*m, 0, free, cup), 0.05) << "and on the way passes where the cup will stand";
  const std::vector<Eigen::Vector3d> interest{cup};
  const auto blocked = after_rest(interest);
  EXPECT_GT(ClosestApproach(*m, 0, blocked, cup), 0.1) << "the arm never sweeps through the cup";
  EXPECT_TRUE(blocked.back().arms[0].attached);
  EXPECT_GT(blocked.back().arms[0].position_error, 0.1) << "it stays short of the hand";
  EXPECT_FALSE(blocked.back().arms[0].near_object);
}

TEST_P(EmbodyTest, TriggerMapsOntoTheGripperRange) {
  auto m = Mapping(GetParam());
  const GripperProfile& g = m->profile().arms[0].gripper;
  ASSERT_FALSE(g.dofs.empty());
  for (double trigger : {0.0, 0.5, 1.0}) {
    ScriptedOperator op;
    op.Wait(0.1).Squeeze(1, trigger, 0.3).Wait(2.0);  // the fingers as fast as the URDF lets them
    const auto frames = RunScript(*m, op);
    for (size_t k = 0; k < g.dofs.size(); ++k) {
      EXPECT_NEAR(frames.back().q[g.dofs[k]], g.open[k] + trigger * (g.closed[k] - g.open[k]), 1e-12);
    }
    EXPECT_NEAR(frames.back().arms[0].gripper, trigger, 1e-12);
  }
}

TEST_P(EmbodyTest, ResetReturnsTheArmsToRestAtABoundedSpeed) {
  auto m = Mapping(GetParam());
  ScriptedOperator op;
  op.Wait(0.2).Reach(1, At(GetParam().reach), 1.0).Wait(0.2).ResetArms().Wait(6.0);
  const auto frames = RunScript(*m, op);  // checks every joint's speed
  EXPECT_EQ(Count(frames, EventType::kArmReset), 2);
  // The arm arrives at rest (no leap there: RunScript checked the speeds), and then goes on to
  // the hand from there, attached.
  const size_t reset = static_cast<size_t>(std::find_if(frames.begin(), frames.end(), [](const BodyOutput& f) {
                                             return !f.events.empty() && f.events.back().type == EventType::kArmReset;
                                           }) - frames.begin());
  ASSERT_LT(reset, frames.size());
  std::vector<double> q(m->chain(0).num_dofs());
  bool at_rest = false;
  for (size_t f = reset; f < frames.size() && !at_rest; ++f) {
    m->chain(0).FromModel(frames[f].q, q);
    at_rest = q == m->profile().arms[0].rest;
  }
  EXPECT_TRUE(at_rest) << "the arm never arrived at rest";
  m->chain(0).FromModel(frames[reset].q, q);
  EXPECT_NE(q, m->profile().arms[0].rest) << "the reset frame is no leap to rest";
  EXPECT_TRUE(frames.back().arms[0].attached);
  EXPECT_LT(frames.back().arms[0].position_error, 1e-4) << "back on the hand after the reset";
}

TEST_P(EmbodyTest, HeadLooksWhereThePersonLooks) {
  auto m = Mapping(GetParam());
  const Eigen::Vector3d target(1.0, 0.6, 0.6);  // ahead, to the left, down
  ScriptedOperator op;
  op.Wait(0.2).LookAt(target, 0.8).Wait(0.5);
  const auto frames = RunScript(*m, op);
  kinematics::KinematicsData fk(m->robot());
  kinematics::ForwardKinematics(m->robot(), fk, frames.back().q, frames.back().X_WB);
  const RigidTransform& X_WE = fk.X_WL(m->profile().eye_link);
  const Eigen::Vector3d to_target = (target - X_WE.translation()).normalized();
  EXPECT_LT(std::acos(std::clamp(X_WE.linear().col(0).dot(to_target), -1.0, 1.0)), 0.12)
      << "the robot's eye looks at what the person looks at";
}

TEST(EmbodyLimitTest, AJointTremblingAtItsLimitReportsItOnce) {
  // The kitchen episode in which the right elbow, carrying the spoon, sits at its straight-arm
  // limit while the hand trembles: once reported on each arrival, it used to report ~40 times.
  auto m = Mapping(kBodies[0]);
  const RigidTransform X_WS = MakeTransformRpy(Eigen::Vector3d(0.4, 0, 0), Eigen::Vector3d::Zero());  // kitchen.json's robot_start
  auto script = LoadScript(deimos::testing::SourceDir() / "worlds/kitchen/scripts/spoon_to_island_right.json", X_WS);
  ASSERT_TRUE(script.ok()) << script.error().message;
  const auto frames = RunScript(*m, *script->op);
  const int elbow = *m->robot().FindDof("r_elbow_flex_joint");
  const model::Dof& d = m->robot().dofs()[elbow];
  int events = 0, at_limit = 0, touches = 0;
  bool was_at = false;
  for (const auto& f : frames) {
    for (const auto& e : f.events) events += e.type == EventType::kJointAtLimit && e.dof == elbow;
    const bool at = f.q[elbow] >= d.upper - 1e-9;
    at_limit += at;
    touches += at && !was_at;
    was_at = at;
  }
  ASSERT_GT(at_limit, 50) << "the elbow spends a while at its limit in this episode";
  ASSERT_GT(touches, 10) << "and trembles on and off it";
  EXPECT_GE(events, 1);
  EXPECT_LE(events, 3) << "reported again for each of " << touches << " touches";
}

TEST_P(EmbodyTest, DeterministicAndAllocationFree) {
  auto m = Mapping(GetParam());
  auto script = [&](ScriptedOperator& op) {
    op.Wait(0.2).Reach(1, At(GetParam().reach), 1.0).Squeeze(1, 1).WalkTo(0.5, 0.2, 0.3).Crouch(1.4).Wait(0.3);
  };
  ScriptedOperator a, b;
  script(a);
  script(b);
  const auto fa = RunScript(*m, a), fb = RunScript(*m, b);
  ASSERT_EQ(fa.size(), fb.size());
  for (size_t f = 0; f < fa.size(); ++f) ASSERT_EQ(fa[f].q, fb[f].q) << "frame " << f;
  // Steady-state frames allocate nothing.
  MappingState state = m->MakeState();
  ScriptedOperator op;
  op.Wait(0.2).Reach(1, At(GetParam().reach), 1.0).Wait(1.0);
  for (int i = 0; i < 20; ++i) m->Step(state, op.Next());
  std::vector<OperatorInput> inputs;
  while (!op.done()) inputs.push_back(op.Next());
  const std::size_t before = deimos::testing::AllocationCount();
  for (const auto& in : inputs) m->Step(state, in);
  EXPECT_EQ(deimos::testing::AllocationCount(), before);
}

TEST_P(EmbodyTest, LocomotionWalksAndSnapTurns) {
  MappingOptions options;
  options.base = BaseMode::kLocomotion;
  auto m = Mapping(GetParam(), options);
  ScriptedOperator op;
  op.Wait(0.2).Stick(0, Eigen::Vector2d(0, 1), 2.0).Wait(0.5).Stick(1, Eigen::Vector2d(1, 0), 0.3).Wait(1.0);
  const auto frames = RunScript(*m, op);
  const RigidTransform& X = frames.back().X_WB;
  EXPECT_NEAR(X.translation().x(), 2.0 * m->profile().comfort.walk_speed, 0.15) << "walked forward";
  EXPECT_NEAR(std::atan2(X.linear()(1, 0), X.linear()(0, 0)), -m->profile().comfort.snap_turn, 0.02)
      << "one snap turn to the right";
}

TEST_P(EmbodyTest, CalibrationMeasuresThePerson) {
  auto m = Mapping(GetParam());
  VirtualPerson person;
  person.height = 1.62;
  person.arm_length = 0.6;
  ScriptedOperator op(person);
  op.Wait(0.1).Calibrate().Wait(0.1);
  MappingState state;
  const auto frames = RunScript(*m, op, &state);
  ASSERT_EQ(Count(frames, EventType::kCalibrationDone), 1);
  EXPECT_NEAR(state.person_eye_height(), 0.936 * 1.62, 0.01);
  EXPECT_NEAR(state.person_arm_length(), 0.6, 0.05);
}

TEST_P(EmbodyTest, EachPartCanBeSwitchedOff) {
  MappingOptions options;
  options.follow_torso = false;
  options.follow_head = false;
  options.follow_arms = false;
  auto m = Mapping(GetParam(), options);
  ScriptedOperator op;
  op.Wait(0.2).Crouch(1.0, 0.5).LookAt({1.0, 1.0, 0.5}, 0.5).Reach(1, At(GetParam().reach), 0.8).Squeeze(1, 1.0).Wait(2.0);
  const auto frames = RunScript(*m, op);
  const MappingState rest = m->MakeState();
  const std::vector<double>& q0 = rest.last().q;
  const auto& p = m->profile();
  EXPECT_EQ(frames.back().q[p.torso_dof], q0[p.torso_dof]);
  EXPECT_EQ(frames.back().q[p.head_pan_dof], q0[p.head_pan_dof]);
  EXPECT_EQ(frames.back().q[p.head_tilt_dof], q0[p.head_tilt_dof]);
  std::vector<double> arm(m->chain(0).num_dofs());
  m->chain(0).FromModel(frames.back().q, arm);
  EXPECT_EQ(arm, p.arms[0].rest);
  EXPECT_EQ(frames.back().q[p.arms[0].gripper.dofs[0]], p.arms[0].gripper.closed[0]) << "the trigger still works";
}

INSTANTIATE_TEST_SUITE_P(Robots, EmbodyTest, ::testing::ValuesIn(kBodies),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(EmbodyTest, NonFiniteInputIsRefused) {
  auto m = Mapping(kBodies[0]);
  MappingState state = m->MakeState();
  OperatorInput in;
  in.hands[1].trigger = std::nan("");
  try {
    m->Step(state, in);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "BodyMapping::Step(): trigger is not finite");
  }
}

// ---------------------------------------------------------------------------------------------

std::string ProfileError(const std::string& json) {
  auto robot = Robot(kBodies[0]);
  auto p = ParseProfile(json, "pr2.json", *robot);
  EXPECT_FALSE(p.ok());
  return p.ok() ? "" : p.error().message;
}

TEST(ProfileTest, ShippedProfilesLoad) {
  for (const Body& b : kBodies) {
    auto robot = Robot(b);
    auto p = LoadProfile(deimos::testing::SourceDir() / b.profile, *robot);
    ASSERT_TRUE(p.ok()) << p.error().message;
    EXPECT_EQ(p->robot, robot->name());
    EXPECT_EQ(p->arms.size(), 2u);
    EXPECT_GE(p->footprint.size(), 4u);
  }
  // The full PR2 from ../shared has the same names: the same profile serves it.
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto full = model::LoadUrdfFile(deimos::testing::SharedDir() / deimos::testing::kSharedRobots[0].path, options, d);
  ASSERT_TRUE(full.ok());
  auto p = LoadProfile(deimos::testing::SourceDir() / "profiles/pr2.json", **full);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_TRUE(BodyMapping::Create(*full, *p).ok());
}

// `deimos profile`: on the PR2 and TIAGo dual the proposal makes the hand-written profiles'
// choices: the arms (side, root, tip), their grippers (joints, which limit is open), the head
// (pan, tilt, camera) and the torso.
TEST(ProposedProfileTest, OnThePr2AndTiagoItChoosesWhatTheWrittenProfilesDo) {
  for (const Body& b : kBodies) {
    SCOPED_TRACE(b.name);
    auto robot = Robot(b);
    auto proposed = ProposeProfile(*robot);
    ASSERT_TRUE(proposed.ok()) << proposed.error().message;
    auto guess = ParseProfile(proposed->json, "proposed.json", *robot);
    ASSERT_TRUE(guess.ok()) << guess.error().message;
    auto written = LoadProfile(deimos::testing::SourceDir() / b.profile, *robot);
    ASSERT_TRUE(written.ok()) << written.error().message;
    EXPECT_EQ(guess->torso_dof, written->torso_dof);
    EXPECT_EQ(guess->head_pan_dof, written->head_pan_dof);
    EXPECT_EQ(guess->head_tilt_dof, written->head_tilt_dof);
    EXPECT_EQ(robot->link(guess->eye_link).name, robot->link(written->eye_link).name);
    std::vector<std::string> ge = guess->envelopes, we = written->envelopes;
    std::sort(ge.begin(), ge.end());
    std::sort(we.begin(), we.end());
    EXPECT_EQ(ge, we);
    EXPECT_EQ(guess->footprint.empty(), written->footprint.empty()) << "a mobile base";
    ASSERT_EQ(guess->arms.size(), written->arms.size()) << proposed->json;
    for (size_t a = 0; a < written->arms.size(); ++a) {
      const ArmProfile& g = guess->arms[a];
      const ArmProfile& w = written->arms[a];
      EXPECT_EQ(g.name, w.name);
      EXPECT_EQ(g.hand, w.hand);
      EXPECT_EQ(g.root, w.root);
      EXPECT_EQ(g.tip, w.tip);
      std::vector<int> gd = g.gripper.dofs, wd = w.gripper.dofs;
      std::sort(gd.begin(), gd.end());
      std::sort(wd.begin(), wd.end());
      EXPECT_EQ(gd, wd) << proposed->json;
      EXPECT_EQ(g.gripper.open.size(), w.gripper.open.size());
      for (size_t k = 0; k < g.gripper.dofs.size() && k < w.gripper.dofs.size(); ++k) {
        const size_t in_w = std::find(w.gripper.dofs.begin(), w.gripper.dofs.end(), g.gripper.dofs[k]) - w.gripper.dofs.begin();
        if (in_w < w.gripper.dofs.size()) {
          EXPECT_EQ(g.gripper.open[k], w.gripper.open[in_w]) << robot->dofs()[g.gripper.dofs[k]].name;
        }
      }
    }
    // It says what it found and how sure it is.
    ASSERT_FALSE(proposed->findings.empty());
    for (const ProfileFinding& f : proposed->findings) {
      EXPECT_TRUE(f.confidence == "sure" || f.confidence == "likely" || f.confidence == "guess") << f.part;
      EXPECT_FALSE(f.why.empty()) << f.part;
    }
  }
}

// On robots without a written profile it gives one that loads and drives a body: Fetch (one arm
// on a mobile base, a torso lift, a pan/tilt head, two finger joints), Panda, UR5, Kinova (no
// gripper joints: its fingers are fixed) and Baxter (two arms on a fixed base, a pan head).
TEST(OneArmTest, ThePersonChoosesTheHandThatDrivesIt) {
  // Fetch, with the profile `deimos profile` proposes: one arm, on the right hand. The left hand
  // reaching elsewhere moves nothing; A pressed on it takes the arm there; A on the right takes
  // it back. The A that takes the arm does not push the gripper out.
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto fetch = model::LoadUrdfFile(deimos::testing::SharedDir() / "robots/fetch_description/robots/fetch.urdf", options, d);
  ASSERT_TRUE(fetch.ok()) << fetch.error().message;
  auto p = ParseProfile(ProposeProfile(**fetch)->json, "fetch.json", **fetch);
  ASSERT_TRUE(p.ok()) << p.error().message;
  ASSERT_EQ(p->arms.size(), 1u);
  ASSERT_EQ(p->arms[0].hand, 1);
  auto m = BodyMapping::Create(*fetch, *p);
  ASSERT_TRUE(m.ok()) << m.error().message;
  const Eigen::Vector3d right(0.7, -0.15, 0.95), left(0.7, 0.25, 1.05);
  ScriptedOperator op;
  op.Wait(0.2).Reach(1, At(right), 1.0).Wait(1.5).Reach(0, At(left), 1.0).Wait(0.5);  // ends at 4.2 s
  op.Press(0, true, 0.3).Wait(3.0);                                                     // ends at 7.5 s
  op.Press(1, true, 0.3).Wait(3.0);                                                     // ends at 10.8 s
  const auto frames = RunScript(**m, op);
  const auto at = [&](double t) -> const BodyOutput& {
    return *std::min_element(frames.begin(), frames.end(),
                             [&](const BodyOutput& a, const BodyOutput& b) { return std::abs(a.time - t) < std::abs(b.time - t); });
  };
  const auto tool_at = [&](const BodyOutput& f) {
    kinematics::KinematicsData fk(**fetch);
    kinematics::ForwardKinematics(**fetch, fk, f.q, f.X_WB);
    return Eigen::Vector3d((fk.X_WL((*m)->chain(0).tip_link()) * (*m)->profile().arms[0].X_TC).translation());
  };
  const BodyOutput& before = at(4.15);  // the left hand is at `left`; the arm is still the right's
  EXPECT_EQ(before.arms[0].hand, 1);
  EXPECT_TRUE(before.arms[0].attached) << before.arms[0].position_error;
  EXPECT_LT((tool_at(before) - before.arms[0].X_WC_target.translation()).norm(), 0.05);
  const BodyOutput& taken = at(7.45);
  EXPECT_EQ(taken.arms[0].hand, 0) << "A on the free left hand took the arm";
  EXPECT_TRUE(taken.arms[0].attached) << taken.arms[0].position_error;
  EXPECT_LT(taken.arms[0].position_error, 0.05);
  EXPECT_GT((tool_at(taken) - tool_at(before)).norm(), 0.3) << "the arm went over to the left hand";
  EXPECT_EQ(taken.arms[0].reach_extension, 0) << "the A that took the arm pushed nothing out";
  const BodyOutput& back = frames.back();
  EXPECT_EQ(back.arms[0].hand, 1) << "A on the right takes it back";
  EXPECT_LT((tool_at(back) - tool_at(before)).norm(), 0.05);
}

TEST(FixedBaseTest, WalkingMovesThePersonNotTheRobot) {
  // The Panda, with the profile `deimos profile` proposes: no wheels, so a fixed base. The arm
  // reaches where the person reaches beside it; the person walks 1.5 m away and the robot stays;
  // a hand there is out of its reach and says so; back beside it, the arm follows again.
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto panda = model::LoadUrdfFile(deimos::testing::SharedDir() / deimos::testing::kSharedRobots[1].path, options, d);
  ASSERT_TRUE(panda.ok()) << panda.error().message;
  auto proposed = ProposeProfile(**panda);
  ASSERT_TRUE(proposed.ok()) << proposed.error().message;
  auto p = ParseProfile(proposed->json, "panda.json", **panda);
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_TRUE(p->fixed_base) << proposed->json;
  auto m = BodyMapping::Create(*panda, *p);
  ASSERT_TRUE(m.ok()) << m.error().message;
  const int hand = (*m)->profile().arms[0].hand;
  const Eigen::Vector3d beside(0.45, 0.0, 0.55);
  ScriptedOperator op;
  op.Wait(0.2).Reach(hand, At(beside), 1.0).Wait(1.0);
  op.WalkTo(1.5, 0.0, 0.0).Reach(hand, At(beside + Eigen::Vector3d(1.5, 0, 0)), 1.0).Wait(1.0);
  op.WalkTo(0.0, 0.0, 0.0).Reach(hand, At(beside), 1.0).Wait(3.0);
  const auto frames = RunScript(**m, op);  // checks every joint's speed
  const RigidTransform& X_WB0 = frames.front().X_WB;
  for (const BodyOutput& f : frames) ASSERT_TRUE(f.X_WB.isApprox(X_WB0, 1e-12)) << "the base moved at " << f.time << " s";
  const auto at = [&](double t) -> const BodyOutput& {  // the frame at time t
    return *std::min_element(frames.begin(), frames.end(),
                             [&](const BodyOutput& a, const BodyOutput& b) { return std::abs(a.time - t) < std::abs(b.time - t); });
  };
  const ArmOutput& beside_arm = at(2.1).arms[0];  // the hand beside the robot for 0.9 s
  EXPECT_TRUE(beside_arm.attached) << "beside the robot the arm follows the hand: " << beside_arm.position_error;
  EXPECT_LT(beside_arm.position_error, 0.05);
  int away_detaches = 0;  // while the person walks away and stands there
  for (const BodyOutput& f : frames) {
    for (const Event& e : f.events) away_detaches += e.type == EventType::kDetached && f.time > 2.1 && f.time < 6.0;
  }
  EXPECT_EQ(away_detaches, 1) << "walked away, the hand leaves the robot's reach: one detach";
  const ArmOutput& away = at(4.5).arms[0];  // the hand 1.5 m on, for 1.5 s
  EXPECT_FALSE(away.attached);
  EXPECT_EQ(away.reason, DetachReason::kBeyondReach) << ToString(away.reason);
  EXPECT_GT(away.position_error, 1.0);
  EXPECT_TRUE(frames.back().arms[0].attached) << "back beside it, the arm follows again";
  EXPECT_LT(frames.back().arms[0].position_error, 0.05);
}

TEST(ProposedProfileTest, OtherRobotsGetAProfileThatDrivesABody) {
  struct Case {
    const char* path;
    size_t arms;
    bool torso, head, gripper, mobile;
  };
  const Case cases[] = {
      {"robots/fetch_description/robots/fetch.urdf", 1, true, true, true, true},
      {deimos::testing::kSharedRobots[1].path, 1, false, false, true, false},  // Panda
      {deimos::testing::kSharedRobots[2].path, 1, false, false, false, false},  // UR5
      {deimos::testing::kSharedRobots[4].path, 1, false, false, false, false},  // Kinova
      {deimos::testing::kSharedRobots[3].path, 2, false, true, true, false},  // Baxter (one finger joint each)
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.path);
    model::UrdfLoadOptions options;
    options.resolve_resources = false;
    Diagnostics d;
    auto robot = model::LoadUrdfFile(deimos::testing::SharedDir() / c.path, options, d);
    ASSERT_TRUE(robot.ok()) << robot.error().message;
    auto proposed = ProposeProfile(**robot);
    ASSERT_TRUE(proposed.ok()) << proposed.error().message;
    auto p = ParseProfile(proposed->json, "proposed.json", **robot);
    ASSERT_TRUE(p.ok()) << p.error().message;
    EXPECT_EQ(p->arms.size(), c.arms) << proposed->json;
    EXPECT_EQ(p->torso_dof >= 0, c.torso) << proposed->json;
    EXPECT_EQ(p->head_pan_dof >= 0, c.head) << proposed->json;
    EXPECT_EQ(!p->footprint.empty(), c.mobile) << proposed->json;
    for (const ArmProfile& arm : p->arms) EXPECT_EQ(!arm.gripper.dofs.empty(), c.gripper) << proposed->json;
    auto mapping = BodyMapping::Create(*robot, *p);
    ASSERT_TRUE(mapping.ok()) << mapping.error().message;
  }
  // Fetch's arm: from its torso lift to the wrist roll, seven joints; the two fingers open at
  // their upper limits; the head camera's colour frame is the eye.
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto fetch = model::LoadUrdfFile(deimos::testing::SharedDir() / cases[0].path, options, d);
  ASSERT_TRUE(fetch.ok());
  auto p = ParseProfile(ProposeProfile(**fetch)->json, "fetch.json", **fetch);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->arms[0].root, "torso_lift_link");
  EXPECT_EQ(p->arms[0].tip, "wrist_roll_link");
  EXPECT_EQ(p->arms[0].gripper.dofs.size(), 2u);
  EXPECT_EQ(p->arms[0].gripper.open[0], (*fetch)->dofs()[p->arms[0].gripper.dofs[0]].upper);
  EXPECT_EQ((*fetch)->link(p->eye_link).name, "head_camera_rgb_frame");
  EXPECT_EQ((*fetch)->dofs()[p->torso_dof].name, "torso_lift_joint");
}

// A robot without an arm: a clear message, no profile.
TEST(ProposedProfileTest, ARobotWithoutAnArmIsAClearError) {
  model::UrdfLoadOptions options;
  options.resolve_resources = false;
  Diagnostics d;
  auto kitchen = model::LoadUrdfFile(deimos::testing::SourceDir() / "worlds/kitchen/kitchen.urdf", options, d);
  ASSERT_TRUE(kitchen.ok());
  auto proposed = ProposeProfile(**kitchen);
  ASSERT_FALSE(proposed.ok());
  EXPECT_EQ(proposed.error().message,
            "robot 'deimos_kitchen' has no arm: no serial chain of 4 or more revolute joints (it has no revolute joint outside a hand); "
            "write a profile by hand (docs/profiles.md)");
}

TEST(ProfileTest, ErrorsNameTheField) {
  const std::string head = R"("head": {"eye_link": "head_mount_kinect_rgb_link"})";
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": {"joint": "spine"}})"),
            "pr2.json: torso.joint: robot 'pr2' has no joint 'spine'");
  EXPECT_EQ(ProfileError(R"({"head": {"eye_link": "eye"}})"), "pr2.json: head.eye_link: robot 'pr2' has no link 'eye'");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "right", "root": "torso_lift_link", "tip": "r_wrist"}]})"),
            "pr2.json: arms[0].tip: robot 'pr2' has no link 'r_wrist'");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "right", "root": "r_wrist_roll_link", "tip": "torso_lift_link"}]})"),
            "pr2.json: arms[0].tip: link 'torso_lift_link' is not below 'r_wrist_roll_link'");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "middle", "root": "a", "tip": "b"}]})"),
            "pr2.json: arms[0].hand: expected \"left\" or \"right\", not \"middle\"");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r", "hand": "right", "root": "torso_lift_link", "tip": "r_wrist_roll_link", "rest": {"r_elbow_flex_joint": 1.0}}]})"),
            "pr2.json: arms[0].rest.r_elbow_flex_joint: 1 is outside the limits [-2.3213, 0]");
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": {"joint": "r_gripper_r_finger_joint"}})"),
            "pr2.json: torso.joint: joint 'r_gripper_r_finger_joint' is not a degree of freedom (fixed or mimic)");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": {"torso_speed": 1}})"), "pr2.json: comfort.torso_speed: unknown setting");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": {"scale_from": 1.2}})"),
            "pr2.json: comfort.scale_from: must be below 1 (a share of the person's arm length)");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": {"follow_position": -0.1}})"),
            "pr2.json: comfort.follow_position: must not be negative");
  EXPECT_EQ(ProfileError("{" + head + R"(, "legs": 2})"), "pr2.json: legs: unknown field (known: robot, base, torso, head, arms, envelopes, comfort)");
  EXPECT_EQ(ProfileError("{" + head + R"(, "envelopes": "base_link"})"), "pr2.json: envelopes: expected an array of link names");
  EXPECT_EQ(ProfileError("{" + head + R"(, "envelopes": ["base_link", "safety_box"]})"),
            "pr2.json: envelopes[1]: robot 'pr2' has no link 'safety_box'");
  EXPECT_EQ(ProfileError(R"({"torso": {"joint": "torso_lift_joint"}})"), "pr2.json: head: missing (at least head.eye_link)");
  EXPECT_EQ(ProfileError("{\"head\": ").rfind("pr2.json: not valid JSON: ", 0), 0u);
  // Found by the fuzzer (fuzz_profile): a number too large for a double used to terminate.
  EXPECT_EQ(ProfileError(R"({"head": 55E555})").rfind("pr2.json: not valid JSON: ", 0), 0u);
  // Found by the fuzzer in CI: a mistyped gripper end, and sections that are not objects, used to
  // throw out of the parser (nlohmann's type_error) and terminate the program.
  const std::string arm = R"("name": "r", "hand": "right", "root": "torso_lift_link", "tip": "r_wrist_roll_link")";
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{)" + arm + R"(, "gripper": {"open": 1, "joints": ["r_gripper_l_finger_joint"]}}]})"),
            "pr2.json: arms[0].gripper.open: expected \"upper\" or \"lower\"");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{)" + arm + R"(, "gripper": []}]})"), "pr2.json: arms[0].gripper: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{)" + arm + R"(, "tool_offset": 3}]})"), "pr2.json: arms[0].tool_offset: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [7]})"), "pr2.json: arms[0]: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "arms": [{"name": "r"}]})"), "pr2.json: arms[0].hand: missing (\"left\" or \"right\")");
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": "torso_lift_joint"})"), "pr2.json: torso: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "torso": {}})"), "pr2.json: torso.joint: expected a string");
  EXPECT_EQ(ProfileError("{" + head + R"(, "base": [1]})"), "pr2.json: base: expected an object");
  EXPECT_EQ(ProfileError("{" + head + R"(, "comfort": 1})"), "pr2.json: comfort: expected an object");
  EXPECT_EQ(ProfileError(R"({"head": null})"), "pr2.json: head: expected an object");
  EXPECT_NE(ProfileError(R"({"robot": "pr2", "base": {"mode": "fly"}})").find("base.mode: expected \"follow_headset\" or \"locomotion\""),
            std::string::npos);
}

}  // namespace
}  // namespace deimos::embody

