#include <gtest/gtest.h>

#include <numbers>

#include "deimos/common/diagnostics.h"
#include "deimos/common/result.h"
#include "deimos/common/transform.h"

namespace deimos {
namespace {

TEST(ResultTest, HoldsValueOrError) {
  Result<int> good = 3;
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 3);
  Result<int> bad = InvalidInput("robot.urdf:3: broken");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().message, "robot.urdf:3: broken");
  EXPECT_THROW((void)bad.value(), std::logic_error);
}

TEST(DiagnosticsTest, PrefixesLocation) {
  Diagnostics d;
  d.Warning("a.urdf", 12, "joint 'x' has no limits");
  d.Error("a.urdf", 0, "two roots");
  d.Report(Severity::kInfo, "", 0, "note");
  EXPECT_EQ(d.entries()[0].message, "a.urdf:12: joint 'x' has no limits");
  EXPECT_EQ(d.entries()[1].message, "a.urdf: two roots");
  EXPECT_EQ(d.entries()[2].message, "note");
  EXPECT_EQ(d.Count(Severity::kWarning), 1);
  EXPECT_TRUE(d.has_errors());
  EXPECT_EQ(d.ErrorText(), "a.urdf: two roots");
}

TEST(TransformTest, RpyRoundTripAndUrdfConvention) {
  const Eigen::Matrix3d R = RotationFromRpy(0.3, -0.4, 1.2);
  const Eigen::Vector3d rpy = RpyFromRotation(R);
  EXPECT_NEAR(rpy.x(), 0.3, 1e-12);
  EXPECT_NEAR(rpy.y(), -0.4, 1e-12);
  EXPECT_NEAR(rpy.z(), 1.2, 1e-12);
  // Yaw of 90 degrees turns x into y.
  const Eigen::Vector3d y = RotationFromRpy(0, 0, std::numbers::pi / 2) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(y.y(), 1.0, 1e-15);
}

TEST(TransformTest, QuaternionHasNonNegativeW) {
  RigidTransform X = MakeTransform({1, 2, 3}, 0, 0, 0, -1);
  EXPECT_EQ(QuaternionXyzw(X), Eigen::Vector4d(0, 0, 0, 1));
  EXPECT_DOUBLE_EQ(X.translation().z(), 3.0);
}

}  // namespace
}  // namespace deimos
