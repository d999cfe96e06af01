#include "deimos/act/planning.h"

#include <ompl/base/ScopedState.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "deimos/common/random.h"

namespace deimos::act {

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

Eigen::Vector3d Planar(const RigidTransform& X) { return {X.translation().x(), X.translation().y(), YawOf(X)}; }

RigidTransform FromPlanar(double x, double y, double yaw, double z) { return YawFrame(Eigen::Vector3d(x, y, z), yaw); }

class SeededSampler final : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

class SeededRRTConnect final : public og::RRTConnect {
 public:
  SeededRRTConnect(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
    setNearestNeighbors<ompl::NearestNeighborsLinear>();
  }
};

struct OmplQuiet {
  OmplQuiet() { ompl::msg::setLogLevel(ompl::msg::LOG_NONE); }
};

}  // namespace

Result<ArmPlan> PlanArm(sim::CollisionChecker& checker, const kinematics::KinematicChain& chain,
                        const RigidTransform& X_WB, std::span<const double> q, std::span<const double> goal,
                        const Obstacles& obstacles, const ArmPlanOptions& options) {
  static const OmplQuiet quiet;
  const auto t0 = Clock::now();
  const int n = chain.num_dofs();
  if (static_cast<int>(goal.size()) != n) return InvalidInput("PlanArm: the goal has the wrong size");
  std::vector<double> model_q(q.begin(), q.end()), start(n);
  chain.FromModel(q, start);
  ArmPlan plan;
  auto valid_at = [&](const double* v, sim::Collision* why = nullptr) {
    chain.ToModel(std::span<const double>(v, n), model_q);
    ++plan.checks;
    sim::Collision c = checker.Check(X_WB, model_q, obstacles.held, obstacles.ignore, obstacles.margin);
    if (why) *why = c;
    return !c.colliding;
  };
  auto segment_free = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double d = 0;
    for (int k = 0; k < n; ++k) d = std::max(d, std::abs(b[k] - a[k]));
    const int steps = std::max(1, static_cast<int>(std::ceil(d / options.resolution)));
    std::vector<double> v(n);
    for (int i = 1; i <= steps; ++i) {
      for (int k = 0; k < n; ++k) v[k] = a[k] + (b[k] - a[k]) * i / steps;
      if (!valid_at(v.data())) return false;
    }
    return true;
  };
  sim::Collision why;
  if (!valid_at(start.data(), &why)) return InvalidInput("the arm's start collides: " + Describe(checker.model(), why));
  std::vector<double> goal_v(goal.begin(), goal.end());
  if (!valid_at(goal_v.data(), &why)) return InvalidInput("the arm's goal collides: " + Describe(checker.model(), why));
  if (segment_free(start, goal_v)) {
    plan.path = {start, goal_v};
    plan.direct = true;
    plan.seconds = Since(t0);
    return plan;
  }

  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (int k = 0; k < n; ++k) {
    const kinematics::ChainDof& d = chain.dofs()[k];
    if (d.bounded) {
      bounds.setLow(k, d.lower);
      bounds.setHigh(k, d.upper);
    } else {  // continuous: a turn either way of the nearer of start and goal
      bounds.setLow(k, std::min(start[k], goal_v[k]) - M_PI);
      bounds.setHigh(k, std::max(start[k], goal_v[k]) + M_PI);
    }
  }
  space->setBounds(bounds);
  const std::uint32_t seed = static_cast<std::uint32_t>(SplitMix64(options.seed).Next());
  space->setStateSamplerAllocator([seed](const ob::StateSpace* s) { return std::make_shared<SeededSampler>(s, seed); });
  og::SimpleSetup setup(space);
  setup.setStateValidityChecker([&](const ob::State* s) {
    return valid_at(s->as<ob::RealVectorStateSpace::StateType>()->values);
  });
  double extent = 0;
  for (int k = 0; k < n; ++k) extent = std::max(extent, bounds.high[k] - bounds.low[k]);
  setup.getSpaceInformation()->setStateValidityCheckingResolution(std::min(0.5, options.resolution / (extent * std::sqrt(n))));
  ob::ScopedState<> a(space), b(space);
  for (int k = 0; k < n; ++k) {
    a[k] = start[k];
    b[k] = goal_v[k];
  }
  setup.setStartAndGoalStates(a, b);
  setup.setPlanner(std::make_shared<SeededRRTConnect>(setup.getSpaceInformation(), seed ^ 0x5bd1e995u));
  int iterations = 0;
  ob::PlannerTerminationCondition stop([&] {
    return ++iterations > options.max_iterations || Since(t0) > options.time_budget;
  });
  const ob::PlannerStatus status = setup.solve(stop);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    plan.seconds = Since(t0);
    return InvalidInput("the arm planner found no path (" + std::to_string(std::min(iterations, options.max_iterations)) +
                        " iterations)");
  }
  const og::PathGeometric& path = setup.getSolutionPath();
  for (std::size_t i = 0; i < path.getStateCount(); ++i) {
    const double* v = path.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values;
    plan.path.emplace_back(v, v + n);
  }
  // Shortcutting: replace the stretch between two random points by a straight motion when free.
  SplitMix64 rng(options.seed * 7919 + 17);
  for (int attempt = 0; attempt < options.shortcuts && plan.path.size() > 2; ++attempt) {
    const int m = static_cast<int>(plan.path.size());
    int i = static_cast<int>(rng.Uniform(0, m)), j = static_cast<int>(rng.Uniform(0, m));
    if (i > j) std::swap(i, j);
    if (j - i < 2) continue;
    if (segment_free(plan.path[i], plan.path[j])) plan.path.erase(plan.path.begin() + i + 1, plan.path.begin() + j);
  }
  plan.seconds = Since(t0);
  return plan;
}

void TimeScale(const model::RobotModel& robot, const Waypoint& from, std::span<const Waypoint> path, double dt,
               const BaseLimits& base, std::vector<Waypoint>& out, double fraction) {
  const int n = robot.num_dofs();
  std::vector<double> vmax(n);
  for (int k = 0; k < n; ++k) {
    const model::Dof& d = robot.dofs()[k];
    const double v = robot.joint(d.joint).limits.velocity;
    vmax[k] = v > 0 ? v : (d.type == model::JointType::kPrismatic ? 0.1 : 1.0);
  }
  const Waypoint* prev = &from;
  for (const Waypoint& w : path) {
    const Eigen::Vector3d a = Planar(prev->X_WB), b = Planar(w.X_WB);
    const double dyaw = std::remainder(b.z() - a.z(), 2 * M_PI);
    double ticks = std::max((b.head<2>() - a.head<2>()).norm() / (fraction * base.speed * dt),
                            std::abs(dyaw) / (fraction * base.turn_speed * dt));
    for (int k = 0; k < n; ++k) ticks = std::max(ticks, std::abs(w.q[k] - prev->q[k]) / (fraction * vmax[k] * dt));
    const int m = std::max(1, static_cast<int>(std::ceil(ticks - 1e-9)));
    for (int i = 1; i <= m; ++i) {
      const double s = static_cast<double>(i) / m;
      Waypoint p;
      p.X_WB = FromPlanar(a.x() + s * (b.x() - a.x()), a.y() + s * (b.y() - a.y()), a.z() + s * dyaw,
                          w.X_WB.translation().z());
      p.q.resize(n);
      for (int k = 0; k < n; ++k) p.q[k] = prev->q[k] + s * (w.q[k] - prev->q[k]);
      out.push_back(std::move(p));
    }
    prev = &w;
  }
}

}  // namespace deimos::act
