#include "eval_report.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "deimos/kinematics/forward_kinematics.h"

namespace deimos::app {

std::string ReportHead(const std::string& title) {
  return "<!doctype html><html><head><meta charset=utf-8><title>" + title +
         "</title><style>"
         "body{font:14px system-ui,sans-serif;margin:24px;color:#222}table{border-collapse:collapse}"
         "td,th{padding:4px 10px;border-bottom:1px solid #ddd;text-align:left;vertical-align:top}.bar{position:relative;"
         "width:200px;height:14px;background:#eee}.bar i{position:absolute;top:0;bottom:0;background:#4a8}.bar b{position:"
         "absolute;top:-2px;bottom:-2px;border-left:2px solid #222;border-right:2px solid #222}small{color:#666}"
         ".views{display:flex;flex-wrap:wrap;gap:16px}.views div{flex:0 0 auto}</style></head><body>";
}

std::string RateBar(const Json& x) {
  char b[256];
  std::snprintf(b, sizeof b, "<div class=bar><i style='width:%.1f%%'></i><b style='left:%.1f%%;width:%.1f%%'></b></div>",
                100 * x["rate"].get<double>(), 100 * x["wilson95"][0].get<double>(),
                100 * (x["wilson95"][1].get<double>() - x["wilson95"][0].get<double>()));
  return b;
}

namespace {

// A furniture box as the top view draws it: its four corners on the floor plan.
struct Footprint {
  Eigen::Vector2d corners[4];
};

std::vector<Footprint> Footprints(const sim::WorldModel& world) {
  std::vector<Footprint> out;
  if (!world.furniture) return out;
  const model::RobotModel& f = *world.furniture;
  kinematics::KinematicsData fk(f);
  kinematics::ForwardKinematics(f, fk, f.ZeroConfiguration());
  for (int l = 0; l < f.num_links(); ++l) {
    for (const model::Collision& c : f.link(l).collisions) {
      if (c.geometry.type != model::GeometryType::kBox) continue;
      const RigidTransform X_WG = fk.X_WL(l) * c.X_LG;
      const Eigen::Vector3d h = 0.5 * c.geometry.box_size;
      // Not the floor, and not a wall's length (a room's walls frame nothing the robot does).
      if ((X_WG.translation().z() + h.z()) < 0.05 || h.x() > 3.5 || h.y() > 3.5) continue;
      Footprint fp;
      int k = 0;
      for (auto [sx, sy] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
        fp.corners[k++] = (X_WG * Eigen::Vector3d(sx * h.x(), sy * h.y(), 0)).head<2>();
      }
      out.push_back(fp);
    }
  }
  return out;
}

}  // namespace

std::string TopViewSvg(const TopView& v, double max_px) {
  const std::vector<Footprint> boxes = v.world ? Footprints(*v.world) : std::vector<Footprint>{};
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  auto grow = [&](const Eigen::Vector2d& p) {
    if (!p.allFinite()) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const Footprint& b : boxes)
    for (const Eigen::Vector2d& c : b.corners) grow(c);
  const sim::Task* task = v.world && v.world->task ? &*v.world->task : nullptr;
  if (task) {
    for (const sim::Placement& p : task->places) grow(task->X_WO(p).translation().head<2>());
  }
  for (const Eigen::Vector2d& p : v.people) grow(p);
  for (const act::TriedPose& t : v.tried) grow({t.x, t.y});
  if (!lo.allFinite()) lo = hi = Eigen::Vector2d::Zero();
  lo -= Eigen::Vector2d::Constant(0.4);
  hi += Eigen::Vector2d::Constant(0.4);
  const Eigen::Vector2d size = hi - lo;
  const double scale = max_px / std::max(size.x(), size.y());
  auto X = [&](double x) { return (x - lo.x()) * scale; };
  auto Y = [&](double y) { return (hi.y() - y) * scale; };
  std::ostringstream out;
  out.precision(5);
  out << "<svg width=" << size.x() * scale << " height=" << size.y() * scale << " style='background:#fafafa'>";
  for (const Footprint& b : boxes) {
    out << "<polygon fill='#ccc' stroke='#999' points='";
    for (const Eigen::Vector2d& c : b.corners) out << X(c.x()) << "," << Y(c.y()) << " ";
    out << "'/>";
  }
  if (task) {
    for (const sim::Placement& p : task->places) {
      const Eigen::Vector3d t = task->X_WO(p).translation();
      out << "<circle cx=" << X(t.x()) << " cy=" << Y(t.y()) << " r=9 fill='none' stroke='#c90' stroke-width='2' />";
    }
  }
  for (const Eigen::Vector2d& p : v.people) {
    out << "<circle cx=" << X(p.x()) << " cy=" << Y(p.y()) << " r=4 fill='#37c' opacity='0.5' />";
  }
  for (const act::TriedPose& t : v.tried) {
    out << "<circle cx=" << X(t.x) << " cy=" << Y(t.y) << " r=2 fill='" << (t.accepted ? "#2a2" : "#d33") << "' opacity='0.4' />";
  }
  for (const Eigen::Vector3d& e : v.ends) out << "<circle cx=" << X(e.x()) << " cy=" << Y(e.y()) << " r=1.5 fill='#000' />";
  out << "</svg>";
  return out.str();
}

Status WriteWorldsReport(const std::string& path, const std::vector<act::EvalWorld>& worlds,
                         const act::WorldEvaluation& eval, const std::vector<Json>& rows, const std::vector<Json>& pooled) {
  std::ofstream out(path);
  if (!out) return Error{ErrorCode::kIo, "cannot write " + path};
  out << ReportHead("deimos eval across worlds")
      << "<h1>The robot alone in every world: breakfast task</h1><p><small>Per object: at rest on the target surface, "
         "upright, within 5 cm of its place, released. embodied: the skills of the world's own demonstrations (the "
         "scripted person); transfer: the first world's skills; heuristic: base poses facing the edge. Bars: success "
         "rate; brackets: 95 % Wilson interval.</small></p><table><tr><th>world</th><th>condition</th><th>per object</th>"
         "<th></th><th>complete runs</th><th>base candidates<br>fetch / deliver (median)</th><th>failures</th>"
         "<th>the scripted person</th></tr>";
  auto row = [&](const Json& j, const std::string& person) {
    char line[512];
    std::snprintf(line, sizeof line, "<tr><td>%s</td><td>%s</td><td>%.1f %% <small>(%d/%d)</small></td><td>",
                  j["world"].get<std::string>().c_str(), j["condition"].get<std::string>().c_str(),
                  100 * j["per_object"]["rate"].get<double>(), j["per_object"]["success"].get<int>(),
                  j["per_object"]["trials"].get<int>());
    out << line << RateBar(j["per_object"]);
    std::snprintf(line, sizeof line, "</td><td>%.1f %% <small>(%d/%d)</small></td><td>%.1f / %.1f</td><td>",
                  100 * j["full_runs"]["rate"].get<double>(), j["full_runs"]["success"].get<int>(),
                  j["full_runs"]["trials"].get<int>(), j["fetch_candidates_median"].get<double>(),
                  j["deliver_candidates_median"].get<double>());
    out << line;
    for (auto& [k, n] : j["failures"].items()) out << k << ": " << n.get<int>() << "<br>";
    out << "</td><td>" << person << "</td></tr>";
  };
  for (const Json& j : rows) {
    std::string person;
    if (j.contains("demos")) {
      const Json& d = j["demos"];
      person = std::to_string(d["placed"].get<int>()) + "/" + std::to_string(d["pick_and_places"].get<int>()) + " placed";
      for (auto& [why, n] : d["left_out"].items()) person += "<br><small>" + std::to_string(n.get<int>()) + " " + why + "</small>";
    }
    row(j, person);
  }
  for (const Json& j : pooled) {
    row(j, j.contains("lowest") ? "<small>lowest: " + j["lowest"]["world"].get<std::string>() + "</small>" : "");
  }
  out << "</table><h2>Top views</h2><p><small>grey: furniture; gold: the places; green/red: where the robot stood / was "
         "turned away (every condition); black: where the objects ended</small></p><div class=views>";
  for (const act::EvalWorld& w : worlds) {
    TopView v;
    v.world = &w.world;
    for (const act::ConditionResult& r : eval.results) {
      if (r.world != w.name) continue;
      v.tried.insert(v.tried.end(), r.tried.begin(), r.tried.end());
      v.ends.insert(v.ends.end(), r.ends.begin(), r.ends.end());
    }
    out << "<div><h3>" << w.name << "</h3>" << TopViewSvg(v, 420) << "</div>";
  }
  out << "</div></body></html>\n";
  if (!out.flush()) return Error{ErrorCode::kIo, "cannot write " + path};
  return {};
}

}  // namespace deimos::app
