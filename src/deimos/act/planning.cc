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
#include <queue>
#include <unordered_map>

#include "deimos/common/random.h"

namespace deimos::act {

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

Eigen::Vector3d Planar(const RigidTransform& X) {
  return {X.translation().x(), X.translation().y(), YawOf(X)};
}

RigidTransform FromPlanar(double x, double y, double yaw, double z) { return YawFrame(Eigen::Vector3d(x, y, z), yaw); }

// Checks of the base at poses along straight segments.
struct BaseChecker {
  sim::CollisionChecker& checker;
  std::span<const double> q;
  const Obstacles& obstacles;
  const BasePlanOptions& options;
  double z;
  long checks = 0;

  sim::Collision At(double x, double y, double yaw) {
    ++checks;
    return checker.Check(FromPlanar(x, y, yaw, z), q, obstacles.held, obstacles.ignore, obstacles.margin);
  }
  bool Free(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const double dyaw = std::remainder(b.z() - a.z(), 2 * M_PI);
    const int n = std::max(1, static_cast<int>(std::ceil(std::max((b.head<2>() - a.head<2>()).norm() / options.step,
                                                                  std::abs(dyaw) / options.yaw_step))));
    for (int i = 1; i <= n; ++i) {
      const double s = static_cast<double>(i) / n;
      const Eigen::Vector2d p = a.head<2>() + s * (b.head<2>() - a.head<2>());
      if (At(p.x(), p.y(), a.z() + s * dyaw).colliding) return false;
    }
    return true;
  }
};

}  // namespace

std::string Describe(const sim::SimModel& model, const sim::Collision& c) {
  std::string who = c.robot_link >= 0 ? model.robot()->link(c.robot_link).name : "the held object";
  std::string what = c.object >= 0 ? model.world().objects.at(c.object).name
                     : c.furniture_link >= 0 ? model.world().furniture->link(c.furniture_link).name
                                             : "something";
  return who + " touches " + what;
}

Result<BasePlan> PlanBase(sim::CollisionChecker& checker, const RigidTransform& from, const RigidTransform& to,
                          std::span<const double> q, const Obstacles& obstacles, const BasePlanOptions& options) {
  const auto t0 = Clock::now();
  BaseChecker bc{checker, q, obstacles, options, to.translation().z()};
  const Eigen::Vector3d a = Planar(from), b = Planar(to);
  BasePlan plan;
  auto done = [&](std::vector<Eigen::Vector3d> pts) {
    for (const Eigen::Vector3d& p : pts) plan.path.push_back(FromPlanar(p.x(), p.y(), p.z(), bc.z));
    plan.checks = bc.checks;
    plan.seconds = Since(t0);
    return plan;
  };
  if (sim::Collision c = bc.At(b.x(), b.y(), b.z()); c.colliding) {
    return InvalidInput("the base's goal collides: " + Describe(checker.model(), c));
  }
  if (bc.Free(a, b)) return done({a, b});

  // Back out of the start straight, until the robot can turn to the goal's heading there.
  std::vector<Eigen::Vector3d> head{a};
  Eigen::Vector3d s = a;
  bool turned = false;
  for (double d = 0; d <= options.backoff_max + 1e-9 && !turned; d += 0.1) {
    const Eigen::Vector3d p(a.x() - d * std::cos(a.z()), a.y() - d * std::sin(a.z()), a.z());
    if (d > 0 && !bc.Free(a, p)) break;
    const Eigen::Vector3d r(p.x(), p.y(), b.z());
    if (bc.Free(p, r)) {
      if (d > 0) head.push_back(p);
      head.push_back(r);
      s = r;
      turned = true;
    }
  }
  if (!turned) {
    return InvalidInput("the base cannot turn towards its goal within " + std::to_string(options.backoff_max) +
                        " m of its start");
  }
  // Come in to the goal straight from behind it.
  Eigen::Vector3d g = b;
  std::vector<Eigen::Vector3d> tail{b};
  for (double d = 0.1; d <= options.backoff_max + 1e-9; d += 0.1) {
    const Eigen::Vector3d p(b.x() - d * std::cos(b.z()), b.y() - d * std::sin(b.z()), b.z());
    if (!bc.Free(p, b)) break;
    g = p;
  }
  if (g != b) tail.insert(tail.begin(), g);
  if (bc.Free(s, g)) {
    head.insert(head.end(), tail.begin(), tail.end());
    return done(head);
  }

  // A* on the floor grid at the goal's heading, from s to g.
  const double h = options.grid;
  auto key = [](int i, int j) { return (static_cast<std::int64_t>(i) << 32) ^ static_cast<std::uint32_t>(j); };
  auto centre = [&](int i, int j) { return Eigen::Vector2d(s.x() + i * h, s.y() + j * h); };
  const int gi = static_cast<int>(std::lround((g.x() - s.x()) / h)), gj = static_cast<int>(std::lround((g.y() - s.y()) / h));
  std::unordered_map<std::int64_t, char> free;  // 1 free, 0 blocked
  auto cell_free = [&](int i, int j) {
    auto [it, fresh] = free.try_emplace(key(i, j), 0);
    if (fresh) {
      const Eigen::Vector2d c = centre(i, j);
      it->second = bc.At(c.x(), c.y(), b.z()).colliding ? 0 : 1;
    }
    return it->second == 1;
  };
  struct Node {
    double f;
    int i, j;
    bool operator<(const Node& o) const { return f > o.f; }
  };
  std::priority_queue<Node> open;
  std::unordered_map<std::int64_t, std::pair<double, std::int64_t>> cost;  // g, parent
  auto heuristic = [&](int i, int j) { return h * std::hypot(i - gi, j - gj); };
  cost[key(0, 0)] = {0.0, key(0, 0)};
  open.push({heuristic(0, 0), 0, 0});
  int expanded = 0;
  bool found = false;
  while (!open.empty() && expanded < options.max_cells) {
    const Node n = open.top();
    open.pop();
    const double gn = cost[key(n.i, n.j)].first;
    if (n.f > gn + heuristic(n.i, n.j) + 1e-9) continue;  // stale
    ++expanded;
    if (n.i == gi && n.j == gj) {
      found = true;
      break;
    }
    for (int di = -1; di <= 1; ++di) {
      for (int dj = -1; dj <= 1; ++dj) {
        if (di == 0 && dj == 0) continue;
        const int i = n.i + di, j = n.j + dj;
        const bool goal_cell = i == gi && j == gj;
        if (!goal_cell && !cell_free(i, j)) continue;
        const double gc = gn + h * std::hypot(di, dj);
        auto it = cost.find(key(i, j));
        if (it != cost.end() && it->second.first <= gc) continue;
        cost[key(i, j)] = {gc, key(n.i, n.j)};
        open.push({gc + heuristic(i, j), i, j});
      }
    }
  }
  if (!found) {
    return InvalidInput("no collision-free path for the base (" + std::to_string(expanded) + " cells searched)");
  }
  std::vector<Eigen::Vector3d> cells;
  for (std::int64_t k = key(gi, gj);;) {
    const int i = static_cast<int>(k >> 32), j = static_cast<int>(static_cast<std::int32_t>(k & 0xffffffff));
    const Eigen::Vector2d c = centre(i, j);
    cells.push_back({c.x(), c.y(), b.z()});
    const std::int64_t parent = cost[k].second;
    if (parent == k) break;
    k = parent;
  }
  std::reverse(cells.begin(), cells.end());
  cells.front() = s;
  cells.back() = g;
  // Shortcut: from each kept point, the furthest one in a straight free line.
  std::vector<Eigen::Vector3d> kept{cells.front()};
  for (size_t i = 0; i + 1 < cells.size();) {
    size_t j = cells.size() - 1;
    while (j > i + 1 && !bc.Free(cells[i], cells[j])) --j;
    kept.push_back(cells[j]);
    i = j;
  }
  head.insert(head.end(), kept.begin() + 1, kept.end() - 1);
  head.insert(head.end(), tail.begin(), tail.end());
  return done(head);
}

namespace {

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
