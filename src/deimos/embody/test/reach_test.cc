// The reach model (the arm stays on the hand unless the hand is where the robot cannot go, and
// a refold sweeps through nothing to grasp) and robots unlike a person: one arm the person
// takes to either hand (Fetch), a fixed base that stays put (Panda).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "deimos/common/test_robots.h"
#include "deimos/common/testing.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/profile_guess.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/embody/test/bodies.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::embody {
namespace {

using namespace deimos::embody::testing;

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

// The PR2 with its reach tolerance cut to `follow` (so the resting hand, about 0.2 m from the
// nearest pose the PR2's arm can take, is beyond it), at rest below `rest_drop`.
std::shared_ptr<const BodyMapping> Pr2Tolerating(double follow, double rest_drop) {
  auto robot = Robot(kBodies[0]);
  auto profile = LoadProfile(deimos::testing::SourceDir() / kBodies[0].profile, *robot);
  EXPECT_TRUE(profile.ok()) << profile.error().message;
  profile->comfort.follow_position = follow;
  profile->comfort.rest_drop = rest_drop;
  auto m = BodyMapping::Create(robot, *profile);
  EXPECT_TRUE(m.ok()) << m.error().message;
  return *m;
}

TEST(ReachModelTest, AHandHangingAtTheSideIsAtRestHoweverFarTheArmIsFromIt) {
  // The hand rests at the hip, further from any pose the arm can take than the tolerance:
  // at rest (below the shoulder, beside it) the arm stays attached; with the rest rule off
  // (rest_drop beyond any hand) the same hand detaches; a hand held out of reach at shoulder
  // height beside the robot is a reach and detaches too.
  const double follow = 0.1;
  auto m = Pr2Tolerating(follow, 0.3);
  ScriptedOperator op;
  op.Wait(0.5).Rest(1, 0.5).Wait(2.0);
  const auto frames = RunScript(*m, op);
  const ArmOutput& arm = frames.back().arms[0];
  EXPECT_GT(arm.position_error, follow) << "the hip is further from the arm than the tolerance";
  EXPECT_TRUE(arm.attached);
  EXPECT_TRUE(arm.resting) << "the HUD says 'at rest'";
  EXPECT_FALSE(arm.near_object);
  EXPECT_EQ(Count(frames, EventType::kDetached, 0), 0);
  // What is recorded is the robot's pose, not the hand's.
  kinematics::KinematicsData fk(m->robot());
  kinematics::ForwardKinematics(m->robot(), fk, frames.back().q, frames.back().X_WB);
  const RigidTransform X_WC = fk.X_WL(m->chain(0).tip_link()) * m->profile().arms[0].X_TC;
  EXPECT_NEAR((X_WC.translation() - arm.X_WC_target.translation()).norm(), arm.position_error, 1e-6);

  auto no_rest = Pr2Tolerating(follow, 10.0);
  ScriptedOperator same;
  same.Wait(0.5).Rest(1, 0.5).Wait(2.0);
  const auto not_resting = RunScript(*no_rest, same);
  EXPECT_FALSE(not_resting.back().arms[0].attached) << "without the rest rule the hip is off the arm";
  EXPECT_EQ(not_resting.back().arms[0].reason, DetachReason::kOffTheArm) << ToString(not_resting.back().arms[0].reason);

  ScriptedOperator out;
  out.Wait(0.5).Reach(1, At(Eigen::Vector3d(0.1, -1.3, 0.936 * out.person().height - 0.3)), 1.0).Wait(2.0);
  const auto reaching = RunScript(*m, out);
  EXPECT_FALSE(reaching.back().arms[0].attached) << "a hand held out of reach at the side is a reach";
  EXPECT_FALSE(reaching.back().arms[0].resting);
  EXPECT_EQ(reaching.back().arms[0].reason, DetachReason::kBeyondReach) << ToString(reaching.back().arms[0].reason);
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

// How far the tool centre of arm `a` strays from the segment from..to over the frames where it
// is near something to grasp.
double StrayFromLine(const BodyMapping& m, int a, const std::vector<BodyOutput>& frames, const Eigen::Vector3d& from,
                     const Eigen::Vector3d& to) {
  kinematics::KinematicsData fk(m.robot());
  double stray = 0;
  for (const BodyOutput& f : frames) {
    if (!f.arms[a].near_object) continue;
    kinematics::ForwardKinematics(m.robot(), fk, f.q, f.X_WB);
    const Eigen::Vector3d p = (fk.X_WL(m.chain(a).tip_link()) * m.profile().arms[a].X_TC).translation();
    const double t = std::clamp((p - from).dot(to - from) / (to - from).squaredNorm(), 0.0, 1.0);
    stray = std::max(stray, (from + t * (to - from) - p).norm());
  }
  return stray;
}

TEST(ReachModelTest, NearSomethingToGraspAnArmThatCannotKeepUpMovesStraight) {
  // The hand can move in jumps (a slow machine's desk frames, a controller found again after
  // losing tracking); the arm, bounded by its joints' speeds, takes several ticks to get there.
  // Near something to grasp it gets there along a straight line, so the gripper lifting away
  // from a bowl it has just put down does not swing sideways into it (each joint at its own
  // speed, it swung 11 mm off the line).
  auto m = Mapping(kBodies[0]);
  const Eigen::Vector3d hand = kBodies[0].reach, lifted = hand + Eigen::Vector3d(0.07, 0, 0.18);
  const std::vector<Eigen::Vector3d> bowl{hand - Eigen::Vector3d(0, 0, 0.08)};  // under the gripper
  ScriptedOperator op;
  op.Wait(0.2).Reach(1, At(hand), 1.0).Wait(1.0);  // at the bowl
  for (int k = 1; k <= 3; ++k) op.Reach(1, At(hand + k / 3.0 * (lifted - hand)), 1 / 90.0).Wait(0.3);  // three jumps
  const auto frames = RunScript(*m, op, nullptr, bowl);
  const auto lift = std::find_if(frames.begin(), frames.end(), [](const BodyOutput& f) { return f.time > 2.2; });
  ASSERT_NE(lift, frames.end());
  ASSERT_TRUE(lift[-1].arms[0].attached);
  ASSERT_LT(lift[-1].arms[0].position_error, 0.005) << "on the hand before the lift";
  EXPECT_TRUE(frames.back().arms[0].attached);
  EXPECT_LT(frames.back().arms[0].position_error, 0.005) << "on the hand after it";
  const std::vector<BodyOutput> lifting(lift, frames.end());
  ASSERT_GT(std::count_if(lifting.begin(), lifting.end(), [](const BodyOutput& f) { return f.arms[0].near_object; }), 20);
  const double stray = StrayFromLine(*m, 0, lifting, hand, lifted);
  EXPECT_LT(stray, 0.005) << "the gripper swung " << stray * 1000 << " mm off its way up";
}

TEST(ReachModelTest, AHandFasterThanTheJointsDetachesTooFastAndIsTakenAgainWhenTheArmIsThere) {
  // Near something to grasp the arm must be on the hand. A hand that jumps 13 cm (a person
  // snatching it back from the bowl, a controller found again) to where the arm can go is
  // further than the joints turn at their URDF speeds in the frames the detach waits: the arm
  // detaches `too_fast` (not refolding: the configuration it goes to is the one it was
  // tracking), follows on at those speeds, and is taken again when it is there. Moved there
  // over a second the same hand stays on the arm.
  auto m = Mapping(kBodies[0]);
  const Eigen::Vector3d hand = kBodies[0].reach, back = hand + Eigen::Vector3d(-0.1, 0, 0.08);
  const std::vector<Eigen::Vector3d> bowl{hand - Eigen::Vector3d(0, 0, 0.08)};  // both within near_object of it
  auto run = [&](double seconds) {
    ScriptedOperator op;
    op.Wait(0.2).Reach(1, At(hand), 1.0).Wait(1.0).Reach(1, At(back), seconds).Wait(1.0);
    return RunScript(*m, op, nullptr, bowl);
  };
  const auto snatched = run(1 / 90.0);
  ASSERT_EQ(Count(snatched, EventType::kDetached, 0), 1);
  for (const auto& f : snatched) {
    for (const auto& e : f.events) {
      if (e.type != EventType::kDetached) continue;
      EXPECT_EQ(e.reason, DetachReason::kTooFast) << ToString(e.reason);
      EXPECT_TRUE(f.arms[0].near_object);
    }
    if (!f.arms[0].attached) {
      EXPECT_EQ(f.arms[0].reason, DetachReason::kTooFast) << "at " << f.time << " s";
    }
  }
  EXPECT_EQ(Count(snatched, EventType::kReattached, 0), 1);
  EXPECT_TRUE(snatched.back().arms[0].attached);
  EXPECT_LT(snatched.back().arms[0].position_error, 0.005);
  const auto moved = run(1.0);
  EXPECT_EQ(Count(moved, EventType::kDetached, 0), 0);
  EXPECT_LT(moved.back().arms[0].position_error, 0.005);
}

TEST(BodyScaleTest, APersonMuchTallerOrSmallerThanTheRobotIsMappedToItsSize) {
  // A 1.1 m child in the PR2 (standing eye height 1.78 m) and a 2.0 m person in TIAGo (1.35 m).
  // Once calibrated, the person's stage is scaled by the robot's standing eye height over
  // theirs: upright, the robot's eyes are at its standing height; crouching lowers them in
  // proportion; the hands are mapped about where the person stood. A 1.75 m person in the PR2
  // stays 1:1 (the torso takes up the difference), and so does anyone with the scaling off.
  struct Case {
    const Body& body;
    double height;
  };
  for (const Case& c : {Case{kBodies[0], 1.1}, Case{kBodies[1], 2.0}}) {
    auto m = Mapping(c.body);
    const double standing = m->standing_eye_height();
    const auto eye_of = [&](const BodyOutput& f) {
      kinematics::KinematicsData fk(m->robot());
      kinematics::ForwardKinematics(m->robot(), fk, f.q, f.X_WB);
      return fk.X_WL(m->profile().eye_link).translation().z();
    };
    VirtualPerson person;
    person.height = c.height;
    const double eye = 0.936 * c.height, k = standing / eye;
    ASSERT_TRUE(k > kBodyScaleRange || k < 1 / kBodyScaleRange) << c.body.name << ": k " << k << ", standing " << standing;
    const Eigen::Vector3d hand_S(0.45, -0.2, 0.75 * eye);  // a hand in front, in the person's stage
    ScriptedOperator op(person);
    op.Wait(0.5).Calibrate().Wait(30.0).Reach(1, At(hand_S), 1.0).Wait(0.5);  // upright: ends at 32.0 s
    op.Crouch(0.9 * eye, 1.0).Wait(30.0);                                     // crouched: ends at 63.0 s
    MappingState state;
    const auto frames = RunScript(*m, op, &state);
    const auto at = [&](double t) -> const BodyOutput& {
      return *std::find_if(frames.begin(), frames.end(), [&](const BodyOutput& f) { return f.time >= t; });
    };
    EXPECT_EQ(at(0.4).body_scale, 1) << "1:1 until calibrated";
    const BodyOutput& upright = at(31.9);
    EXPECT_NEAR(upright.body_scale, k, 1e-3) << c.body.name;
    EXPECT_NEAR(state.person_eye_height(), eye, 2e-3);
    EXPECT_NEAR(eye_of(upright), standing, 0.01) << c.body.name << ": upright, the robot's eyes at its standing height";
    const Eigen::Vector2d centre = upright.body_centre;
    EXPECT_LT(centre.norm(), 0.01) << "where the person stood to calibrate";
    const Eigen::Vector3d mapped = Eigen::Vector3d(centre.x(), centre.y(), 0) +
                                   k * (hand_S - Eigen::Vector3d(centre.x(), centre.y(), 0));
    EXPECT_LT((upright.arms[0].X_WC_target.translation() - mapped).norm(), 0.005) << "the hand scaled about the centre";
    EXPECT_NEAR(eye_of(frames.back()), k * 0.9 * eye, 0.01) << c.body.name << ": crouched, the robot's eyes lower in proportion";
  }
  auto pr2 = Mapping(kBodies[0]);
  ScriptedOperator adult;
  adult.Wait(0.5).Calibrate().Wait(1.0);
  EXPECT_EQ(RunScript(*pr2, adult).back().body_scale, 1);
  MappingOptions off;
  off.scaled_body = false;
  VirtualPerson child;
  child.height = 1.1;
  ScriptedOperator op(child);
  op.Wait(0.5).Calibrate().Wait(1.0);
  EXPECT_EQ(RunScript(*Mapping(kBodies[0], off), op).back().body_scale, 1);
}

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

// The robot's body, for the checks of where its base may stand (the scripted person, the
// executor), is what no arm's joint but the first moves: the base, the torso, the head, the
// shoulders. A gripper's fingers hang below the wrist and are the arm's, not the body's (they
// were, when only the first moving joint above a link was looked at: a finger's own joint is in
// no arm's chain, and a gripper over a counter held the base away from it).
TEST(BodyLinksTest, TheBodyIsWhatNoArmMovesAndTheFingersAreTheArms) {
  struct Expect {
    const char* link;
    bool body;
  };
  const std::vector<std::vector<Expect>> expected = {
      {{"base_link", true}, {"torso_lift_link", true}, {"head_tilt_link", true}, {"r_shoulder_pan_link", true},
       {"l_shoulder_pan_link", true}, {"r_upper_arm_link", false}, {"l_forearm_link", false},
       {"r_gripper_palm_link", false}, {"r_gripper_l_finger_link", false}, {"l_gripper_r_finger_tip_link", false}},
      {{"base_link", true}, {"torso_lift_link", true}, {"head_2_link", true}, {"arm_right_1_link", true},
       {"arm_left_2_link", false}, {"hand_right_palm_link", false}, {"hand_right_index_flex_3_link", false},
       {"hand_left_thumb_flex_2_link", false}}};
  for (size_t b = 0; b < expected.size(); ++b) {
    auto m = Mapping(kBodies[b]);
    ASSERT_TRUE(m);
    const std::vector<std::uint8_t> body = m->BodyLinks();
    ASSERT_EQ(static_cast<int>(body.size()), m->robot().num_links());
    for (const Expect& e : expected[b]) {
      const auto l = m->robot().FindLink(e.link);
      ASSERT_TRUE(l) << kBodies[b].name << ": " << e.link;
      EXPECT_EQ(body[*l] != 0, e.body) << kBodies[b].name << ": " << e.link;
    }
  }
}

}  // namespace
}  // namespace deimos::embody
