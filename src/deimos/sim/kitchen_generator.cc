// The layout of a generated kitchen: room, pieces of furniture, obstacles, the task; checked
// for free floor and reachability on a grid. The URDF and world texts are kitchen_writer.cc's.
#include "deimos/sim/kitchen_generator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>

#include "deimos/sim/kitchen_layout.h"

namespace deimos::sim {

namespace internal {

double Random::Uniform(double lo, double hi) {
  // splitmix64: the same numbers on every platform and standard library.
  state_ += 0x9E3779B97F4A7C15ull;
  std::uint64_t z = state_;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return lo + (hi - lo) * static_cast<double>(z >> 11) * 0x1.0p-53;
}

int Random::Int(int lo, int hi) { return std::min(hi, lo + static_cast<int>(Uniform(0, hi - lo + 1))); }

Eigen::Vector2d Footprint::ToLocal(const Eigen::Vector2d& p_W) const {
  const Eigen::Vector2d d = p_W - c;
  return {std::cos(yaw) * d.x() + std::sin(yaw) * d.y(), -std::sin(yaw) * d.x() + std::cos(yaw) * d.y()};
}

Eigen::Vector2d Footprint::ToWorld(const Eigen::Vector2d& p_L) const {
  return c + Eigen::Vector2d(std::cos(yaw) * p_L.x() - std::sin(yaw) * p_L.y(), std::sin(yaw) * p_L.x() + std::cos(yaw) * p_L.y());
}

double Footprint::Distance(const Eigen::Vector2d& p_W) const {
  if (round) return std::max(0.0, (p_W - c).norm() - half.x());
  const Eigen::Vector2d l = ToLocal(p_W);
  return Eigen::Vector2d(std::max(0.0, std::abs(l.x()) - half.x()), std::max(0.0, std::abs(l.y()) - half.y())).norm();
}

bool Footprint::Overlaps(const Footprint& o, double margin) const {
  // Separating axes of two rectangles (a round footprint as its square: conservative).
  const Footprint* f[2] = {this, &o};
  for (int i = 0; i < 2; ++i) {
    for (int axis = 0; axis < 2; ++axis) {
      const double a = f[i]->yaw + axis * M_PI / 2;
      const Eigen::Vector2d n(std::cos(a), std::sin(a));
      double extent[2], centre[2];
      for (int k = 0; k < 2; ++k) {
        const double ck = std::cos(f[k]->yaw), sk = std::sin(f[k]->yaw);
        const Eigen::Vector2d ex(ck, sk), ey(-sk, ck);
        extent[k] = f[k]->half.x() * std::abs(n.dot(ex)) + f[k]->half.y() * std::abs(n.dot(ey));
        centre[k] = n.dot(f[k]->c);
      }
      if (std::abs(centre[0] - centre[1]) > extent[0] + extent[1] + margin) return false;
    }
  }
  return true;
}

Footprint Piece::Outline() const { return {c, yaw, {depth / 2, width / 2}, false}; }

Footprint Piece::FrontZone(double zone) const {
  Footprint f{ToWorld({-depth / 2 - zone / 2, 0}), yaw, {zone / 2, width / 2}, false};
  return f;
}

Eigen::Vector2d Piece::ToWorld(const Eigen::Vector2d& p_L) const { return Outline().ToWorld(p_L); }

}  // namespace internal

namespace {

using internal::Footprint;
using internal::Layout;
using internal::Piece;
using internal::PieceKind;
using internal::Random;

// The kinds a working surface can be, and their heights within the options' range.
Piece MakePiece(PieceKind kind, double height, Random& r) {
  Piece p;
  p.kind = kind;
  p.height = height;
  switch (kind) {
    case PieceKind::kCounter:
      p.depth = r.Uniform(0.58, 0.66);
      p.width = r.Uniform(1.6, 2.6);
      if (r.Uniform(0, 1) < 0.6) {  // a sink at one end or in the middle, leaving >= 0.95 m free
        const double basin = r.Uniform(0.45, 0.6);
        const double free = p.width - basin - 0.1;
        if (free >= 0.95) {
          const double at = r.Uniform(0, 1) < 0.5 ? -p.width / 2 + 0.05 : p.width / 2 - 0.05 - basin;
          p.sink = {at, at + basin};
        }
      }
      break;
    case PieceKind::kIsland:
      p.depth = r.Uniform(0.8, 1.0);
      p.width = r.Uniform(1.2, 1.9);
      break;
    case PieceKind::kTable:
      p.depth = r.Uniform(0.7, 0.9);
      p.width = r.Uniform(1.1, 1.7);
      break;
    case PieceKind::kShelf:
      p.depth = r.Uniform(0.42, 0.5);
      p.width = r.Uniform(1.0, 1.4);
      break;
  }
  if (kind == PieceKind::kCounter || kind == PieceKind::kIsland) {
    // Drawers under the top and doors below them, on the working side, where no sink is.
    const int fronts = static_cast<int>(p.width / 0.5);
    for (int k = 0; k < fronts; ++k) {
      const double y0 = -p.width / 2 + 0.02 + k * 0.5, y1 = y0 + 0.46;
      if (p.sink && y1 > p.sink->first - 0.02 && y0 < p.sink->second + 0.02) continue;
      const double u = r.Uniform(0, 1);
      if (u < 0.35) p.drawers.push_back((y0 + y1) / 2);
      else if (u < 0.6) p.doors.push_back((y0 + y1) / 2);
    }
  }
  return p;
}

double HeightFor(PieceKind kind, const KitchenOptions& o, Random& r, double lo, double hi) {
  // Tables are lower than counters; every kind stays within the options' range.
  double a = o.min_height, b = o.max_height;
  switch (kind) {
    case PieceKind::kTable: b = std::min(b, 0.82); break;
    case PieceKind::kCounter:
    case PieceKind::kIsland: a = std::max(a, 0.80); break;
    case PieceKind::kShelf: break;
  }
  a = std::max(a, lo);
  b = std::min(b, hi);
  if (a > b) return -1;
  return std::round(r.Uniform(a, b) * 1000) / 1000;  // to the millimetre, as a carpenter builds it
}

// Puts `p` against wall `wall` of the room (its back on the wall) or anywhere, turned anyhow.
void Place(Piece& p, const Layout& l, bool against_wall, Random& r) {
  const double hx = l.room.x() / 2, hy = l.room.y() / 2;
  if (against_wall) {
    const int wall = r.Int(0, 3);
    const double along = wall < 2 ? hy : hx;
    const double s = r.Uniform(-along + p.width / 2 + 0.05, along - p.width / 2 - 0.05);
    switch (wall) {
      case 0: p.c = {hx - p.depth / 2, s}, p.yaw = 0; break;
      case 1: p.c = {-hx + p.depth / 2, s}, p.yaw = M_PI; break;
      case 2: p.c = {s, hy - p.depth / 2}, p.yaw = M_PI / 2; break;
      default: p.c = {s, -hy + p.depth / 2}, p.yaw = -M_PI / 2; break;
    }
    return;
  }
  p.yaw = r.Uniform(-M_PI, M_PI);
  p.c = {r.Uniform(-hx + 1.0, hx - 1.0), r.Uniform(-hy + 1.0, hy - 1.0)};
}

bool InsideRoom(const Footprint& f, const Layout& l) {
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      const Eigen::Vector2d corner = f.ToWorld({sx * f.half.x(), sy * f.half.y()});
      if (std::abs(corner.x()) > l.room.x() / 2 + 1e-9 || std::abs(corner.y()) > l.room.y() / 2 + 1e-9) return false;
    }
  }
  return true;
}

// A new piece fits: inside the room, clear of every footprint and of every front zone (and its
// own front zone clear of every footprint).
bool Fits(const Piece& p, const Layout& l, double zone) {
  const Footprint f = p.Outline(), z = p.FrontZone(zone);
  if (!InsideRoom(f, l) || !InsideRoom(z, l)) return false;
  for (const Piece& q : l.pieces) {
    if (f.Overlaps(q.Outline(), 0.15) || f.Overlaps(q.FrontZone(zone), 0.05) || z.Overlaps(q.Outline(), 0.05)) return false;
  }
  return true;
}

bool ObstacleFits(const Footprint& f, const Layout& l, double zone) {
  if (!InsideRoom(f, l)) return false;
  for (const Piece& q : l.pieces) {
    if (f.Overlaps(q.Outline(), 0.08) || f.Overlaps(q.FrontZone(zone), 0.1)) return false;
  }
  for (const internal::Obstacle& o : l.obstacles) {
    if (f.Overlaps(o.outline, 0.1)) return false;
  }
  return true;
}

// The free floor for a round base of radius `clearance` on a 5 cm grid, flooded from the start:
// whether every point of `goals` is reached.
bool Reachable(const Layout& l, const Eigen::Vector2d& start, const std::vector<Eigen::Vector2d>& goals, double clearance) {
  constexpr double kCell = 0.05;
  const int nx = static_cast<int>(l.room.x() / kCell), ny = static_cast<int>(l.room.y() / kCell);
  auto centre = [&](int i, int j) { return Eigen::Vector2d(-l.room.x() / 2 + (i + 0.5) * kCell, -l.room.y() / 2 + (j + 0.5) * kCell); };
  auto free = [&](const Eigen::Vector2d& p) {
    if (std::abs(p.x()) > l.room.x() / 2 - clearance || std::abs(p.y()) > l.room.y() / 2 - clearance) return false;
    for (const Piece& q : l.pieces) {
      if (q.Outline().Distance(p) < clearance) return false;
    }
    for (const internal::Obstacle& o : l.obstacles) {
      if (o.outline.Distance(p) < clearance) return false;
    }
    return true;
  };
  auto cell = [&](const Eigen::Vector2d& p) {
    return std::pair{std::clamp(static_cast<int>((p.x() + l.room.x() / 2) / kCell), 0, nx - 1),
                     std::clamp(static_cast<int>((p.y() + l.room.y() / 2) / kCell), 0, ny - 1)};
  };
  std::vector<char> seen(static_cast<size_t>(nx) * ny, 0);
  const auto [si, sj] = cell(start);
  if (!free(centre(si, sj))) return false;
  std::deque<std::pair<int, int>> open{{si, sj}};
  seen[si * ny + sj] = 1;
  while (!open.empty()) {
    const auto [i, j] = open.front();
    open.pop_front();
    for (const auto& [di, dj] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
      const int a = i + di, b = j + dj;
      if (a < 0 || b < 0 || a >= nx || b >= ny || seen[a * ny + b]) continue;
      seen[a * ny + b] = free(centre(a, b)) ? 1 : 2;
      if (seen[a * ny + b] == 1) open.push_back({a, b});
    }
  }
  return std::all_of(goals.begin(), goals.end(), [&](const Eigen::Vector2d& g) {
    const auto [i, j] = cell(g);
    return seen[i * ny + j] == 1;
  });
}

// Where the objects start on the source and go on the target (surface frame: x in from the
// edge, y along it), on the surface's free part; false when it is too narrow.
bool ChooseSpots(Layout& l, Random& r) {
  const Piece& from = l.pieces[0];
  const Piece& to = l.pieces[1];
  const auto [f0, f1] = from.FreeSpan();
  const auto [t0, t1] = to.FreeSpan();
  if (f1 - f0 < 0.8 || t1 - t0 < 0.9) return false;
  // Three slots along each free span, in a random order; bowl, cup and spoon take them.
  auto slots = [&](double a, double b, double spacing) {
    const double width = 2 * spacing, at = r.Uniform(a + 0.12, b - 0.12 - width);
    std::vector<double> y{at, at + spacing, at + 2 * spacing};
    for (int k = 2; k > 0; --k) std::swap(y[k], y[r.Int(0, k)]);
    return y;
  };
  const std::vector<double> ys = slots(f0, f1, std::min(0.26, (f1 - f0 - 0.24) / 2));
  const std::vector<double> yp = slots(t0, t1, std::min(0.32, (t1 - t0 - 0.24) / 2));
  for (int k = 0; k < 3; ++k) {
    l.spawns[k] = {r.Uniform(0.14, std::min(0.24, from.depth - 0.16)), ys[k], r.Uniform(-M_PI, M_PI)};
    l.places[k] = {r.Uniform(0.22, std::min(0.32, to.depth - 0.14)), yp[k], k == 2 ? M_PI / 2 : 0.0};
  }
  return true;
}

Status Validate(const KitchenOptions& o) {
  auto bad = [](const std::string& what) { return InvalidInput("world generate: " + what); };
  if (!(o.min_height >= 0.5 && o.max_height <= 1.3 && o.min_height <= o.max_height)) {
    return bad("--min-height and --max-height: expected 0.5 <= min <= max <= 1.3 m (got " + std::to_string(o.min_height) +
               " and " + std::to_string(o.max_height) + ")");
  }
  if (!(o.max_height_difference >= 0 && o.max_height_difference <= 0.5)) {
    return bad("--max-height-difference: expected 0 to 0.5 m (got " + std::to_string(o.max_height_difference) + ")");
  }
  if (o.min_obstacles < 0 || o.max_obstacles > 6 || o.min_obstacles > o.max_obstacles) {
    return bad("--obstacles: expected 0 <= min <= max <= 6 (got " + std::to_string(o.min_obstacles) + "-" +
               std::to_string(o.max_obstacles) + ")");
  }
  if (!(o.min_room >= 4.5 && o.max_room <= 15 && o.min_room <= o.max_room)) {
    return bad("--room: expected 4.5 <= min <= max <= 15 m (got " + std::to_string(o.min_room) + "-" + std::to_string(o.max_room) + ")");
  }
  if (!(o.clearance >= 0.2 && o.clearance <= 0.8) || !(o.front_zone >= 0.6 && o.front_zone <= 2.0)) {
    return bad("--clearance 0.2-0.8 m and the front zone 0.6-2.0 m");
  }
  return {};
}

// One attempt at a layout; false when something did not fit.
bool TryLayout(const KitchenOptions& o, Random& r, Layout& l) {
  l = Layout{};
  l.room = {r.Uniform(o.min_room, o.max_room), r.Uniform(o.min_room, o.max_room)};
  const PieceKind kinds[] = {PieceKind::kCounter, PieceKind::kIsland, PieceKind::kTable, PieceKind::kShelf};
  // The source and the target: kinds, heights (within the difference), where they stand.
  const PieceKind from_kind = kinds[r.Int(0, 3)], to_kind = kinds[r.Int(0, 3)];
  const double h_from = HeightFor(from_kind, o, r, 0, 10);
  if (h_from < 0) return false;
  const double h_to = HeightFor(to_kind, o, r, h_from - o.max_height_difference, h_from + o.max_height_difference);
  if (h_to < 0) return false;
  for (auto [kind, h] : {std::pair{from_kind, h_from}, std::pair{to_kind, h_to}}) {
    Piece p = MakePiece(kind, h, r);
    bool placed = false;
    for (int t = 0; t < 40 && !placed; ++t) {
      Place(p, l, kind == PieceKind::kCounter || kind == PieceKind::kShelf, r);
      placed = Fits(p, l, o.front_zone);
    }
    if (!placed) return false;
    l.pieces.push_back(p);
  }
  if ((l.pieces[0].c - l.pieces[1].c).norm() < 1.8) return false;  // the robot carries across the room
  // Other furniture, for a kitchen that is not only its task.
  const int others = r.Int(0, 2);
  for (int k = 0; k < others; ++k) {
    const PieceKind kind = kinds[r.Int(0, 3)];
    const double height = HeightFor(kind, o, r, 0, 10);
    if (height < 0) continue;  // a kind the options' heights leave out (a table above 0.82 m)
    Piece p = MakePiece(kind, height, r);
    for (int t = 0; t < 20; ++t) {
      Place(p, l, kind == PieceKind::kCounter || kind == PieceKind::kShelf, r);
      if (Fits(p, l, o.front_zone)) {
        l.pieces.push_back(p);
        break;
      }
    }
  }
  // Obstacles near the work areas: beside a front zone or just past it.
  const int obstacles = r.Int(o.min_obstacles, o.max_obstacles);
  for (int k = 0, tries = 0; k < obstacles && tries < 200; ++tries) {
    internal::Obstacle ob;
    ob.kind = static_cast<internal::ObstacleKind>(r.Int(0, 2));
    const Piece& near = l.pieces[r.Int(0, 1)];
    const double side = r.Uniform(0, 1) < 0.5 ? -1 : 1;
    const Eigen::Vector2d p_L(r.Uniform(-near.depth / 2 - o.front_zone - 0.4, -near.depth / 2 - 0.2),
                              side * r.Uniform(near.width / 2 + 0.25, near.width / 2 + 0.9));
    ob.yaw = r.Uniform(-M_PI, M_PI);
    const double radius = ob.kind == internal::ObstacleKind::kChair ? 0.22 : ob.kind == internal::ObstacleKind::kBin ? r.Uniform(0.14, 0.2) : 0.19;
    ob.size = radius;
    ob.height = ob.kind == internal::ObstacleKind::kBin ? r.Uniform(0.45, 0.65) : ob.kind == internal::ObstacleKind::kStool ? r.Uniform(0.6, 0.75) : 0.9;
    ob.outline = {near.ToWorld(p_L), ob.yaw, {radius, radius}, ob.kind != internal::ObstacleKind::kChair};
    if (!ObstacleFits(ob.outline, l, o.front_zone)) continue;
    l.obstacles.push_back(ob);
    ++k;
  }
  if (static_cast<int>(l.obstacles.size()) < o.min_obstacles) return false;
  if (!ChooseSpots(l, r)) return false;
  // The robot's start: free floor, away from everything, and both work areas reachable from it
  // (where a base stands abreast of every start and every place).
  std::vector<Eigen::Vector2d> goals;
  for (int k = 0; k < 3; ++k) {
    goals.push_back(l.pieces[0].ToWorld({-l.pieces[0].depth / 2 - 0.55, l.spawns[k].y()}));
    goals.push_back(l.pieces[1].ToWorld({-l.pieces[1].depth / 2 - 0.55, l.places[k].y()}));
  }
  for (int t = 0; t < 60; ++t) {
    const Eigen::Vector2d s(r.Uniform(-l.room.x() / 2 + 0.7, l.room.x() / 2 - 0.7), r.Uniform(-l.room.y() / 2 + 0.7, l.room.y() / 2 - 0.7));
    bool clear = true;
    for (const Piece& q : l.pieces) clear = clear && q.Outline().Distance(s) > 0.7 && q.FrontZone(o.front_zone).Distance(s) > 0.1;
    for (const internal::Obstacle& ob : l.obstacles) clear = clear && ob.outline.Distance(s) > 0.7;
    if (!clear) continue;
    if (!Reachable(l, s, goals, o.clearance)) return false;
    l.start = s;
    l.start_yaw = r.Uniform(-M_PI, M_PI);
    return true;
  }
  return false;
}

}  // namespace

Result<GeneratedKitchen> GenerateKitchen(const KitchenOptions& options) {
  if (Status s = Validate(options); !s.ok()) return s.error();
  Random r(options.seed);
  Layout layout;
  for (int attempt = 0; attempt < 500; ++attempt) {
    if (!TryLayout(options, r, layout)) continue;
    return internal::WriteLayout(layout, options);
  }
  return InvalidInput("world generate: no valid kitchen for seed " + std::to_string(options.seed) +
                      " in 500 attempts (the room too small for the furniture, or the heights too narrow?)");
}

}  // namespace deimos::sim
