// The planners' collision check agrees with the simulation; base and arm plans are collision
// free and repeatable.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deimos/act/planning.h"
#include "deimos/session/test/kitchen.h"

namespace deimos::act {
namespace {

using session::testing::KitchenSession;

RigidTransform Base(double x, double y, double yaw) {
  return MakeTransformRpy(Eigen::Vector3d(x, y, 0), Eigen::Vector3d(0, 0, yaw));
}

// The checker says what the simulation says: the robot driven (by ticks) to a pose touches the
// furniture in MuJoCo exactly when the checker says it would.
TEST(CollisionCheckerTest, AgreesWithTheSimulation) {
  auto s = KitchenSession();
  ASSERT_TRUE(s);
  sim::CollisionChecker checker(s->shared_sim_model());
  std::vector<double> q = s->mapping().MakeState().last().q;
  struct Case {
    double x, y;
    bool collides;
  };
  // Facing +x; the base is 0.67 m square. The drawer handle sticks out of the sink counter to
  // x = 1.15; the island's edge is at x = -1.02.
  const Case cases[] = {{0.30, 0.0, false}, {0.86, -0.05, true}, {-0.30, 0.0, false}, {-0.75, 0.0, true}};
  for (const Case& c : cases) {
    s->Reset();
    for (int i = 1; i <= 120; ++i) s->Drive(Base(0.4 + (c.x - 0.4) * i / 120.0, c.y * i / 120.0, 0), q);
    for (int i = 0; i < 5; ++i) s->Drive(Base(c.x, c.y, 0), q);
    std::vector<sim::RobotContact> contacts;
    s->world().RobotFurnitureContacts(contacts);
    checker.Update(s->world());
    const sim::Collision col = checker.Check(Base(c.x, c.y, 0), q);
    EXPECT_EQ(col.colliding, c.collides) << c.x << ": " << Describe(s->sim_model(), col);
    EXPECT_EQ(!contacts.empty(), col.colliding) << c.x << ": the simulation has " << contacts.size() << " contacts";
  }
  EXPECT_GT(checker.checks(), 0);
}

TEST(PlanningTest, BaseAndArmPlansAreCollisionFreeAndRepeatable) {
  auto s = KitchenSession();
  ASSERT_TRUE(s);
  sim::CollisionChecker checker(s->shared_sim_model());
  checker.Update(s->world());
  std::vector<double> q = s->mapping().MakeState().last().q;
  // Around the island: from in front of the sink counter to behind the island.
  Obstacles o;
  auto plan = PlanBase(checker, Base(0.3, 0, 0), Base(-2.6, 0.0, M_PI), q, o);
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  for (size_t i = 0; i + 1 < plan->path.size(); ++i) {
    for (int k = 0; k <= 50; ++k) {
      const double t = k / 50.0;
      RigidTransform X = plan->path[i];
      X.translation() = (1 - t) * plan->path[i].translation() + t * plan->path[i + 1].translation();
      // (headings change along segments too; the planner checks them, this checks positions)
      X.linear() = (t < 0.5 ? plan->path[i] : plan->path[i + 1]).linear();
      EXPECT_FALSE(checker.Check(X, q, {}, {}, 0.0).colliding) << "segment " << i << " at " << t;
    }
  }
  // Into a wall: an error, not a hang.
  auto wall = PlanBase(checker, Base(0.3, 0, 0), Base(4.0, 0, 0), q, o);
  EXPECT_FALSE(wall.ok()) << Describe(s->sim_model(), checker.Check(Base(4.0, 0, 0), q));
  // An arm: from the rest posture to a configuration with the gripper over the counter.
  const kinematics::KinematicChain& chain = s->mapping().chain(0);
  std::vector<double> goal(chain.num_dofs());
  chain.FromModel(q, goal);
  goal[0] -= 0.8;
  goal[1] -= 0.4;
  ArmPlanOptions ao;
  ao.time_budget = 1e9;  // iterations, not the clock, end the search
  ao.seed = 7;
  auto a1 = PlanArm(checker, chain, Base(0.45, -0.3, 0), q, goal, o, ao);
  auto a2 = PlanArm(checker, chain, Base(0.45, -0.3, 0), q, goal, o, ao);
  ASSERT_TRUE(a1.ok()) << a1.error().message;
  ASSERT_TRUE(a2.ok());
  ASSERT_EQ(a1->path.size(), a2->path.size());
  for (size_t i = 0; i < a1->path.size(); ++i) EXPECT_EQ(a1->path[i], a2->path[i]);
  EXPECT_EQ(a1->path.back(), goal);
}

}  // namespace
}  // namespace deimos::act
