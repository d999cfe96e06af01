#include "deimos/sim/base_path.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <queue>
#include <unordered_map>

namespace deimos::sim {

namespace {

using Clock = std::chrono::steady_clock;

// A base pose on the floor: x, y, yaw.
using Pose2 = Eigen::Vector3d;

Pose2 Planar(const RigidTransform& X) { return {X.translation().x(), X.translation().y(), YawOf(X)}; }

// Checks of the base at poses along straight segments.
struct BaseChecker {
  CollisionChecker& checker;
  std::span<const double> q;
  const Obstacles& obstacles;
  const BasePlanOptions& options;
  double z;
  long checks = 0;

  Collision At(const Pose2& p) {
    ++checks;
    return checker.Check(YawFrame(Eigen::Vector3d(p.x(), p.y(), z), p.z()), q, obstacles.held, obstacles.ignore,
                         obstacles.margin);
  }
  bool Free(const Pose2& a, const Pose2& b) {
    const double dyaw = std::remainder(b.z() - a.z(), 2 * M_PI);
    const int n = std::max(1, static_cast<int>(std::ceil(std::max((b.head<2>() - a.head<2>()).norm() / options.step,
                                                                  std::abs(dyaw) / options.yaw_step))));
    for (int i = 1; i <= n; ++i) {
      const double s = static_cast<double>(i) / n;
      const Eigen::Vector2d p = a.head<2>() + s * (b.head<2>() - a.head<2>());
      if (At(Pose2(p.x(), p.y(), a.z() + s * dyaw)).colliding) return false;
    }
    return true;
  }
};

// `p` moved `d` backwards along its own heading.
Pose2 Behind(const Pose2& p, double d) { return {p.x() - d * std::cos(p.z()), p.y() - d * std::sin(p.z()), p.z()}; }

// Moves out of the start straight (backwards, else back and to a side, else to a side) until
// the base can turn to `yaw` there the shorter way round; failing that anywhere, the longer way.
// The poses after the start, ending turned; nothing when it cannot turn within backoff_max.
std::optional<std::vector<Pose2>> TurnOut(BaseChecker& bc, const Pose2& a, double yaw) {
  const double turn = std::remainder(yaw - a.z(), 2 * M_PI);
  const double other = turn > 0 ? turn - 2 * M_PI : turn + 2 * M_PI;
  // Turns at p (appended to out): the shorter way in one piece, the longer in three of less
  // than half a turn each.
  auto turned = [&](const Pose2& p, bool longer, std::vector<Pose2>& out) {
    const double by = longer ? other : turn;
    const int pieces = longer ? 3 : 1;
    if (longer && std::abs(turn) < 1e-3) return false;
    Pose2 at = p;
    for (int k = 1; k <= pieces; ++k) {
      const Pose2 next(p.x(), p.y(), k == pieces ? yaw : p.z() + by * k / pieces);
      if (!bc.Free(at, next)) return false;
      out.push_back(next);
      at = next;
    }
    return true;
  };
  const double c = std::cos(a.z()), s = std::sin(a.z());
  const Eigen::Vector2d back(-c, -s), left(-s, c);
  const Eigen::Vector2d ways[] = {back, (back + left).normalized(), (back - left).normalized(), left, -left};
  for (bool longer : {false, true}) {
    std::vector<Pose2> out;
    if (turned(a, longer, out)) return out;
    for (const Eigen::Vector2d& way : ways) {
      for (double d = 0.1; d <= bc.options.backoff_max + 1e-9; d += 0.1) {
        const Pose2 p(a.x() + d * way.x(), a.y() + d * way.y(), a.z());
        if (!bc.Free(a, p)) break;
        out.assign({p});
        if (turned(p, longer, out)) return out;
      }
    }
  }
  return std::nullopt;
}

// The furthest point behind the goal (up to backoff_max) from which the base comes in straight.
Pose2 ComeInFrom(BaseChecker& bc, const Pose2& b) {
  Pose2 g = b;
  for (double d = 0.1; d <= bc.options.backoff_max + 1e-9; d += 0.1) {
    const Pose2 p = Behind(b, d);
    if (!bc.Free(p, b)) break;
    g = p;
  }
  return g;
}

// A* on the floor grid at s's heading, from s to g: the cells' centres, s and g at the ends;
// nothing when no path is found within max_cells (`expanded` says how many were searched).
std::optional<std::vector<Pose2>> GridSearch(BaseChecker& bc, const Pose2& s, const Pose2& g, int& expanded) {
  const double h = bc.options.grid;
  auto key = [](int i, int j) { return (static_cast<std::int64_t>(i) << 32) ^ static_cast<std::uint32_t>(j); };
  auto centre = [&](int i, int j) { return Pose2(s.x() + i * h, s.y() + j * h, s.z()); };
  const int gi = static_cast<int>(std::lround((g.x() - s.x()) / h)), gj = static_cast<int>(std::lround((g.y() - s.y()) / h));
  std::unordered_map<std::int64_t, char> free;  // 1 free, 0 blocked
  auto cell_free = [&](int i, int j) {
    auto [it, fresh] = free.try_emplace(key(i, j), 0);
    if (fresh) it->second = bc.At(centre(i, j)).colliding ? 0 : 1;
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
  expanded = 0;
  bool found = false;
  while (!open.empty() && expanded < bc.options.max_cells) {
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
        if (!(i == gi && j == gj) && !cell_free(i, j)) continue;
        const double gc = gn + h * std::hypot(di, dj);
        auto it = cost.find(key(i, j));
        if (it != cost.end() && it->second.first <= gc) continue;
        cost[key(i, j)] = {gc, key(n.i, n.j)};
        open.push({gc + heuristic(i, j), i, j});
      }
    }
  }
  if (!found) return std::nullopt;
  std::vector<Pose2> cells;
  for (std::int64_t k = key(gi, gj);;) {
    const int i = static_cast<int>(k >> 32), j = static_cast<int>(static_cast<std::int32_t>(k & 0xffffffff));
    cells.push_back(centre(i, j));
    const std::int64_t parent = cost[k].second;
    if (parent == k) break;
    k = parent;
  }
  std::reverse(cells.begin(), cells.end());
  cells.front() = s;
  cells.back() = g;
  return cells;
}

// From each kept point, the furthest one in a straight free line.
std::vector<Pose2> Shortcut(BaseChecker& bc, const std::vector<Pose2>& cells) {
  std::vector<Pose2> kept{cells.front()};
  for (size_t i = 0; i + 1 < cells.size();) {
    size_t j = cells.size() - 1;
    while (j > i + 1 && !bc.Free(cells[i], cells[j])) --j;
    kept.push_back(cells[j]);
    i = j;
  }
  return kept;
}

}  // namespace

std::string Describe(const SimModel& model, const Collision& c) {
  std::string who = c.robot_link >= 0 ? model.robot()->link(c.robot_link).name : "the held object";
  std::string what = c.object >= 0 ? model.world().objects.at(c.object).name
                     : c.furniture_link >= 0 ? model.world().furniture->link(c.furniture_link).name
                                             : "something";
  return who + " touches " + what;
}

bool BaseMotionFree(CollisionChecker& checker, const RigidTransform& from, const RigidTransform& to,
                    std::span<const double> q, const Obstacles& obstacles, const BasePlanOptions& options) {
  BaseChecker bc{checker, q, obstacles, options, to.translation().z()};
  return bc.Free(Planar(from), Planar(to));
}

Result<BasePlan> PlanBase(CollisionChecker& checker, const RigidTransform& from, const RigidTransform& to,
                          std::span<const double> q, const Obstacles& obstacles, const BasePlanOptions& options) {
  const auto t0 = Clock::now();
  BaseChecker bc{checker, q, obstacles, options, to.translation().z()};
  const Pose2 a = Planar(from), b = Planar(to);
  BasePlan plan;
  auto done = [&](const std::vector<Pose2>& pts) {
    for (const Pose2& p : pts) plan.path.push_back(YawFrame(Eigen::Vector3d(p.x(), p.y(), bc.z), p.z()));
    plan.checks = bc.checks;
    plan.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    return plan;
  };
  if (Collision c = bc.At(b); c.colliding) return InvalidInput("the base's goal collides: " + Describe(checker.model(), c));
  if (bc.Free(a, b)) return done({a, b});

  const Pose2 g = ComeInFrom(bc, b);
  std::vector<Pose2> tail{b};
  if (g != b) tail.insert(tail.begin(), g);
  // Turned near the start, then across at the goal's heading; else (a narrow way the base
  // passes only as it stands) across at the start's heading and turned near the goal.
  std::string why = "the base cannot turn towards its goal within " + std::to_string(options.backoff_max) + " m of its start";
  for (bool turn_first : {true, false}) {
    std::optional<std::vector<Pose2>> turn = TurnOut(bc, turn_first ? a : g, turn_first ? b.z() : a.z());
    if (!turn) continue;
    std::vector<Pose2> path{a}, end;  // end: before g, the turn out of its approach walked backwards
    if (turn_first) path.insert(path.end(), turn->begin(), turn->end());
    else end.assign(turn->rbegin(), turn->rend());
    const Pose2 from = path.back(), to = end.empty() ? g : end.front();
    if (!bc.Free(from, to)) {
      int expanded = 0;
      std::optional<std::vector<Pose2>> cells = GridSearch(bc, from, to, expanded);
      if (!cells) {
        why = "no collision-free path for the base (" + std::to_string(expanded) + " cells searched)";
        continue;
      }
      const std::vector<Pose2> kept = Shortcut(bc, *cells);
      if (kept.size() > 2) path.insert(path.end(), kept.begin() + 1, kept.end() - 1);
    }
    path.insert(path.end(), end.begin(), end.end());
    path.insert(path.end(), tail.begin(), tail.end());
    return done(path);
  }
  return InvalidInput(why);
}

}  // namespace deimos::sim
