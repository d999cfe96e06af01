// The body mapping driven by a scripted operator, the same assertions for the project's PR2 and
// TIAGo dual (nothing robot-specific in the code): base, torso, head, arms, grippers, reset,
// calibration, limits, determinism, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "deimos/common/testing.h"
#include "deimos/common/testing_alloc.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/script.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/embody/test/bodies.h"

namespace deimos::embody {
namespace {

using namespace deimos::embody::testing;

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

}  // namespace
}  // namespace deimos::embody
