// The robot alone: the planners' collision check agrees with the simulation, plans are free
// and within the limits, the executor does the cup task and says why when it cannot.
#include <gtest/gtest.h>

#include <cmath>

#include "deimos/act/evaluation.h"
#include "deimos/act/planning.h"
#include "deimos/common/testing.h"
#include "deimos/session/test/kitchen.h"

namespace deimos::act {
namespace {

using session::testing::KitchenSession;

RigidTransform Base(double x, double y, double yaw) {
  return MakeTransformRpy(Eigen::Vector3d(x, y, 0), Eigen::Vector3d(0, 0, yaw));
}

// The checker says what the simulation says: the robot driven (by ticks, within its limits)
// to a pose collides there in MuJoCo exactly when the checker says so.
TEST(CollisionCheckerTest, AgreesWithTheSimulation) {
  auto s = KitchenSession();
  ASSERT_TRUE(s);
  sim::CollisionChecker checker(s->shared_sim_model());
  const std::vector<double> rest = s->mapping().MakeState().last().q;
  struct Case {
    double x, y, yaw;
    bool collides;
  };
  // The sink counter's front is at x = 1.18, the drawer handle sticks out to 1.15; the PR2's
  // base is 0.668 m square.
  const Case cases[] = {{0.40, 0.0, 0.0, false}, {0.75, -0.3, 0.0, false}, {0.86, -0.3, 0.0, true}, {0.95, 0.6, 0.0, true}};
  for (const Case& c : cases) {
    s->Reset();
    for (int i = 0; i < 200; ++i) s->Drive(Base(c.x * i / 199.0 + 0.4 * (1 - i / 199.0), c.y * i / 199.0, c.yaw), rest);
    for (int i = 0; i < 5; ++i) s->Drive(Base(c.x, c.y, c.yaw), rest);
    std::vector<sim::RobotContact> contacts;
    s->world().RobotFurnitureContacts(contacts);
    checker.Update(s->world());
    const sim::Collision col = checker.Check(Base(c.x, c.y, c.yaw), rest);
    EXPECT_EQ(col.colliding, c.collides) << c.x << ", " << c.y << ": " << Describe(s->sim_model(), col);
    EXPECT_EQ(!contacts.empty(), c.collides) << c.x << ", " << c.y << ": " << contacts.size() << " contacts";
  }
}

}  // namespace
}  // namespace deimos::act
