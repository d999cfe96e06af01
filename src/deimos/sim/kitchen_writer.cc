// The texts of a generated kitchen: its furniture URDF (primitives, each visual with its
// collision, the project's textures), its world file with the breakfast task, its task card.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deimos/sim/kitchen_layout.h"

namespace deimos::sim {

namespace internal {

namespace {

std::string F(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4f", std::abs(v) < 5e-5 ? 0.0 : v);
  return b;
}

const char* KindName(PieceKind k) {
  switch (k) {
    case PieceKind::kCounter: return "counter";
    case PieceKind::kIsland: return "island";
    case PieceKind::kTable: return "table";
    case PieceKind::kShelf: return "shelf";
  }
  return "piece";
}

// A link's geometry: each box or cylinder a visual and the same collision.
class LinkWriter {
 public:
  explicit LinkWriter(std::ostringstream& out) : out_(out) {}
  void Box(const std::string& name, double x, double y, double z, double sx, double sy, double sz, const std::string& material,
           double yaw = 0) {
    Shape(name, x, y, z, yaw, "<box size=\"" + F(sx) + " " + F(sy) + " " + F(sz) + "\"/>", material);
  }
  void Cylinder(const std::string& name, double x, double y, double z, double radius, double length, const std::string& material) {
    Shape(name, x, y, z, 0, "<cylinder radius=\"" + F(radius) + "\" length=\"" + F(length) + "\"/>", material);
  }

 private:
  void Shape(const std::string& name, double x, double y, double z, double yaw, const std::string& geometry, const std::string& material) {
    const std::string origin = "<origin xyz=\"" + F(x) + " " + F(y) + " " + F(z) + "\" rpy=\"0 0 " + F(yaw) + "\"/>";
    out_ << "    <visual name=\"" << name << "\">" << origin << "<geometry>" << geometry << "</geometry><material name=\"" << material
         << "\"/></visual>\n    <collision name=\"" << name << "\">" << origin << "<geometry>" << geometry << "</geometry></collision>\n";
  }
  std::ostringstream& out_;
};

std::string Inertial(double mass) {
  const std::string i = F(mass * 0.02);
  return "    <inertial><origin xyz=\"0 0 0\"/><mass value=\"" + F(mass) + "\"/><inertia ixx=\"" + i + "\" ixy=\"0\" ixz=\"0\" iyy=\"" + i +
         "\" iyz=\"0\" izz=\"" + i + "\"/></inertial>\n";
}

std::string FixedJoint(const std::string& child, double x, double y, double yaw) {
  return "  <joint name=\"" + child + "_joint\" type=\"fixed\"><parent link=\"room\"/><child link=\"" + child + "\"/><origin xyz=\"" +
         F(x) + " " + F(y) + " 0\" rpy=\"0 0 " + F(yaw) + "\"/></joint>\n";
}

// A counter or an island: carcass (lowered under a sink), top (around the basin), basin, and
// its drawers and doors as links of their own on joints without <dynamics> (held shut by the
// simulation's defaults: docs/worlds.md).
void CarcassPiece(std::ostringstream& out, const std::string& name, const Piece& p, GeneratedKitchen& k) {
  const double d = p.depth, w = p.width, h = p.height, top = 0.04;
  out << "  <link name=\"" << name << "\">\n";
  LinkWriter lw(out);
  const double front = -d / 2 + 0.03;  // the carcass stands 3 cm back under the top
  auto carcass = [&](const std::string& part, double y0, double y1, double height) {
    lw.Box(part, (front + d / 2) / 2, (y0 + y1) / 2, height / 2, d / 2 - front, y1 - y0, height, "wood");
  };
  if (p.sink) {
    const auto [s0, s1] = *p.sink;
    const double x0 = -d / 2 + 0.08, x1 = d / 2 - 0.08, depth = 0.18;
    if (s0 > -w / 2 + 1e-6) carcass("carcass_a", -w / 2, s0, h - top);
    if (s1 < w / 2 - 1e-6) carcass("carcass_b", s1, w / 2, h - top);
    carcass("carcass_sink", s0, s1, h - top - depth - 0.02);
    if (s0 > -w / 2 + 1e-6) lw.Box("top_a", 0, (-w / 2 + s0) / 2, h - top / 2, d, s0 + w / 2, top, "counter");
    if (s1 < w / 2 - 1e-6) lw.Box("top_b", 0, (s1 + w / 2) / 2, h - top / 2, d, w / 2 - s1, top, "counter");
    lw.Box("top_front", (-d / 2 + x0) / 2, (s0 + s1) / 2, h - top / 2, x0 + d / 2, s1 - s0, top, "counter");
    lw.Box("top_back", (x1 + d / 2) / 2, (s0 + s1) / 2, h - top / 2, d / 2 - x1, s1 - s0, top, "counter");
    lw.Box("basin_bottom", (x0 + x1) / 2, (s0 + s1) / 2, h - depth, x1 - x0, s1 - s0, 0.01, "steel");
    lw.Box("basin_wall0", x0 + 0.005, (s0 + s1) / 2, h - depth / 2, 0.01, s1 - s0, depth, "steel");
    lw.Box("basin_wall1", x1 - 0.005, (s0 + s1) / 2, h - depth / 2, 0.01, s1 - s0, depth, "steel");
    lw.Box("basin_wall2", (x0 + x1) / 2, s0 + 0.005, h - depth / 2, x1 - x0, 0.01, depth, "steel");
    lw.Box("basin_wall3", (x0 + x1) / 2, s1 - 0.005, h - depth / 2, x1 - x0, 0.01, depth, "steel");
    ++k.sinks;
  } else {
    carcass("carcass", -w / 2, w / 2, h - top);
    lw.Box("top", 0, 0, h - top / 2, d, w, top, p.kind == PieceKind::kIsland ? "island_top" : "counter");
  }
  out << "  </link>\n" << FixedJoint(name, p.c.x(), p.c.y(), p.yaw);
  // Drawers: a front and a tray that slides out along -x; doors: a panel on a vertical hinge.
  int n = 0;
  for (double y : p.drawers) {
    const std::string dn = name + "_drawer" + std::to_string(n++);
    out << "  <link name=\"" << dn << "\">\n" << Inertial(1.5);
    LinkWriter dw(out);
    dw.Box("front", -0.01, 0, 0, 0.02, 0.44, 0.14, "wood");
    dw.Box("tray_bottom", 0.2, 0, -0.06, 0.38, 0.4, 0.01, "wood");
    dw.Box("handle", -0.045, 0, 0.02, 0.02, 0.16, 0.02, "handle");
    out << "  </link>\n  <joint name=\"" << dn << "_joint\" type=\"prismatic\"><parent link=\"" << name << "\"/><child link=\"" << dn
        << "\"/><origin xyz=\"" << F(front) << " " << F(y) << " " << F(h - 0.04 - 0.1) << "\"/><axis xyz=\"-1 0 0\"/>"
        << "<limit lower=\"0\" upper=\"0.35\" effort=\"50\" velocity=\"0.5\"/></joint>\n";
    ++k.drawers;
  }
  n = 0;
  for (double y : p.doors) {
    const std::string dn = name + "_door" + std::to_string(n++);
    const double height = h - 0.04 - 0.22, side = (n % 2) ? -1 : 1;  // hinged on alternate sides
    out << "  <link name=\"" << dn << "\">\n" << Inertial(2.0);
    LinkWriter dw(out);
    dw.Box("panel", -0.01, -side * 0.22, height / 2, 0.02, 0.44, height, "wood");
    dw.Box("handle", -0.035, -side * 0.4, height - 0.1, 0.02, 0.02, 0.14, "handle");
    out << "  </link>\n  <joint name=\"" << dn << "_joint\" type=\"revolute\"><parent link=\"" << name << "\"/><child link=\"" << dn
        << "\"/><origin xyz=\"" << F(front) << " " << F(y + side * 0.22) << " 0.06\"/><axis xyz=\"0 0 1\"/><limit lower=\""
        << (side > 0 ? "-1.5708" : "0") << "\" upper=\"" << (side > 0 ? "0" : "1.5708") << "\" effort=\"50\" velocity=\"1\"/></joint>\n";
    ++k.doors;
  }
}

void TablePiece(std::ostringstream& out, const std::string& name, const Piece& p) {
  const double d = p.depth, w = p.width, h = p.height;
  out << "  <link name=\"" << name << "\">\n";
  LinkWriter lw(out);
  lw.Box("top", 0, 0, h - 0.015, d, w, 0.03, "table");
  int n = 0;
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      lw.Box("leg" + std::to_string(n++), sx * (d / 2 - 0.06), sy * (w / 2 - 0.06), (h - 0.03) / 2, 0.05, 0.05, h - 0.03, "table");
    }
  }
  out << "  </link>\n" << FixedJoint(name, p.c.x(), p.c.y(), p.yaw);
}

void ShelfPiece(std::ostringstream& out, const std::string& name, const Piece& p) {
  const double d = p.depth, w = p.width, h = p.height;
  out << "  <link name=\"" << name << "\">\n";
  LinkWriter lw(out);
  lw.Box("side_a", 0, -w / 2 + 0.015, (h - 0.03) / 2, d, 0.03, h - 0.03, "wood");
  lw.Box("side_b", 0, w / 2 - 0.015, (h - 0.03) / 2, d, 0.03, h - 0.03, "wood");
  lw.Box("back", d / 2 - 0.01, 0, (h - 0.03) / 2, 0.02, w - 0.06, h - 0.03, "wood");
  lw.Box("board_low", 0, 0, 0.06, d - 0.02, w - 0.06, 0.025, "wood");
  lw.Box("board_mid", 0, 0, h * 0.5, d - 0.02, w - 0.06, 0.025, "wood");
  lw.Box("top", 0, 0, h - 0.015, d, w, 0.03, "counter");
  out << "  </link>\n" << FixedJoint(name, p.c.x(), p.c.y(), p.yaw);
}

void ObstacleLink(std::ostringstream& out, const std::string& name, const Obstacle& o) {
  out << "  <link name=\"" << name << "\">\n";
  LinkWriter lw(out);
  switch (o.kind) {
    case ObstacleKind::kChair: {
      const double s = o.size * 2 * 0.95 / std::sqrt(2.0);  // the seat's side: its corners within the radius
      lw.Box("seat", 0, 0, 0.45, s, s, 0.04, "table");
      int n = 0;
      for (double sx : {-1.0, 1.0}) {
        for (double sy : {-1.0, 1.0}) lw.Box("leg" + std::to_string(n++), sx * (s / 2 - 0.03), sy * (s / 2 - 0.03), 0.215, 0.035, 0.035, 0.43, "table");
      }
      lw.Box("back", s / 2 - 0.015, 0, 0.45 + 0.02 + 0.22, 0.03, s, 0.44, "table");
      break;
    }
    case ObstacleKind::kBin:
      lw.Cylinder("bin", 0, 0, o.height / 2, o.size, o.height, "steel");
      break;
    case ObstacleKind::kStool:
      lw.Cylinder("seat", 0, 0, o.height - 0.02, o.size * 0.9, 0.04, "table");
      lw.Cylinder("post", 0, 0, (o.height - 0.04) / 2, 0.025, o.height - 0.04, "steel");
      lw.Cylinder("foot", 0, 0, 0.015, o.size, 0.03, "steel");
      break;
  }
  out << "  </link>\n" << FixedJoint(name, o.outline.c.x(), o.outline.c.y(), o.yaw);
}

// JSON as dump(2) writes it, with arrays of numbers on one line ([1.2, 0, 3]).
std::string CompactArrays(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size();) {
    if (text[i] == '[') {
      const size_t close = text.find(']', i);
      const std::string inner = text.substr(i + 1, close - i - 1);
      if (close != std::string::npos && inner.find_first_not_of("0123456789.-+eE, \n") == std::string::npos) {
        std::string items;
        for (char c : inner) {
          if (c == '\n' || c == ' ') continue;
          items += c;
          if (c == ',') items += ' ';
        }
        out += "[" + items + "]";
        i = close + 1;
        continue;
      }
    }
    out += text[i++];
  }
  return out;
}

std::string Colour(Random& r, double red, double green, double blue, double spread) {
  return F(std::clamp(red + r.Uniform(-spread, spread), 0.0, 1.0)) + " " + F(std::clamp(green + r.Uniform(-spread, spread), 0.0, 1.0)) +
         " " + F(std::clamp(blue + r.Uniform(-spread, spread), 0.0, 1.0)) + " 1";
}

}  // namespace

GeneratedKitchen WriteLayout(const Layout& l, const KitchenOptions& o) {
  GeneratedKitchen k;
  k.name = "kitchen_" + std::to_string(o.seed);
  k.world_file = k.name + ".json";
  k.furniture_file = k.name + ".urdf";
  Random colours(o.seed ^ 0xC0105ull);
  std::ostringstream u;
  // (No double hyphen in an XML comment: "seed N", not the option.)
  u << "<?xml version=\"1.0\"?>\n<!-- A kitchen made by deimos world generate, seed " << o.seed
    << " (docs/worlds.md): primitives, SI units, z up, textured by the project's textures. -->\n<robot name=\"" << k.name << "\">\n"
    << "  <material name=\"wood\"><color rgba=\"" << Colour(colours, 0.66, 0.48, 0.32, 0.08) << "\"/><texture filename=\"textures/wood.png\"/></material>\n"
    << "  <material name=\"counter\"><color rgba=\"" << Colour(colours, 0.52, 0.52, 0.54, 0.08) << "\"/><texture filename=\"textures/stone.png\"/></material>\n"
    << "  <material name=\"island_top\"><color rgba=\"" << Colour(colours, 0.45, 0.47, 0.5, 0.08) << "\"/><texture filename=\"textures/stone.png\"/></material>\n"
    << "  <material name=\"table\"><color rgba=\"" << Colour(colours, 0.55, 0.40, 0.28, 0.1) << "\"/><texture filename=\"textures/wood.png\"/></material>\n"
    << "  <material name=\"steel\"><color rgba=\"0.72 0.74 0.77 1\"/><texture filename=\"textures/brushed.png\"/></material>\n"
    << "  <material name=\"floor\"><color rgba=\"" << Colour(colours, 0.64, 0.61, 0.56, 0.06) << "\"/><texture filename=\"textures/tiles.png\"/></material>\n"
    << "  <material name=\"wall\"><color rgba=\"0.90 0.89 0.85 1\"/><texture filename=\"textures/plaster.png\"/></material>\n"
    << "  <material name=\"handle\"><color rgba=\"0.2 0.2 0.2 1\"/></material>\n"
    << "  <link name=\"room\">\n";
  {
    LinkWriter lw(u);
    const double hx = l.room.x() / 2, hy = l.room.y() / 2;
    lw.Box("floor", 0, 0, -0.05, l.room.x(), l.room.y(), 0.1, "floor");
    lw.Box("wall0", hx + 0.05, 0, 1.3, 0.1, l.room.y() + 0.2, 2.6, "wall");
    lw.Box("wall1", -hx - 0.05, 0, 1.3, 0.1, l.room.y() + 0.2, 2.6, "wall");
    lw.Box("wall2", 0, hy + 0.05, 1.3, l.room.x(), 0.1, 2.6, "wall");
    lw.Box("wall3", 0, -hy - 0.05, 1.3, l.room.x(), 0.1, 2.6, "wall");
  }
  u << "  </link>\n";
  std::vector<std::string> names;
  int count[4] = {0, 0, 0, 0};
  for (size_t i = 0; i < l.pieces.size(); ++i) {
    const Piece& p = l.pieces[i];
    const std::string name = std::string(KindName(p.kind)) + std::to_string(count[static_cast<int>(p.kind)]++);
    names.push_back(name);
    if (p.kind == PieceKind::kTable) TablePiece(u, name, p);
    else if (p.kind == PieceKind::kShelf) ShelfPiece(u, name, p);
    else CarcassPiece(u, name, p, k);
  }
  const char* obstacle_names[] = {"chair", "bin", "stool"};
  int per_kind[3] = {0, 0, 0};
  for (const Obstacle& ob : l.obstacles) {
    const int kind = static_cast<int>(ob.kind);
    ObstacleLink(u, std::string(obstacle_names[kind]) + std::to_string(per_kind[kind]++), ob);
  }
  u << "</robot>\n";
  k.urdf = u.str();
  k.obstacles = static_cast<int>(l.obstacles.size());

  // The world file: the source's and the target's surface frames on their free spans.
  using nlohmann::json;
  auto surface = [&](size_t i) {
    const Piece& p = l.pieces[i];
    const auto [a, b] = p.FreeSpan();
    const Eigen::Vector2d edge = p.ToWorld({-p.depth / 2, (a + b) / 2});
    return std::pair{json{{"link", names[i]}, {"edge", {{"xyz", {std::round(edge.x() * 1e4) / 1e4, std::round(edge.y() * 1e4) / 1e4, p.height}},
                                                        {"yaw", std::round(p.yaw * 1e6) / 1e6}}},
                          {"depth", std::round(p.depth * 1e4) / 1e4}, {"width", std::round((b - a) * 1e4) / 1e4}},
                     (a + b) / 2};
  };
  const json from = surface(0).first;
  const auto [to, to_mid] = surface(1);
  const char* objects[] = {"bowl", "cup", "spoon"};
  json j_objects = json::array(), places = json::array();
  const Piece& src = l.pieces[0];
  for (int n = 0; n < 3; ++n) {
    const Eigen::Vector2d p = src.ToWorld({-src.depth / 2 + l.spawns[n].x(), l.spawns[n].y()});
    const double yaw = std::remainder(src.yaw + l.spawns[n].z(), 2 * M_PI);
    j_objects.push_back({{"name", objects[n]}, {"urdf", std::string("objects/") + objects[n] + ".urdf"},
                         // 2 mm above the top: a box resting exactly on a turned box is one MuJoCo
                         // 2.2's box-box test can answer with a contact 0.2-1 m deep, which throws it.
                         {"spawn", {{"xyz", {std::round(p.x() * 1e4) / 1e4, std::round(p.y() * 1e4) / 1e4, src.height + 0.002}},
                                    {"rpy", {0, 0, std::round(yaw * 1e4) / 1e4}}}}});
    json place = {{"object", objects[n]},
                  {"xy", {std::round(l.places[n].x() * 1e4) / 1e4, std::round((l.places[n].y() - to_mid) * 1e4) / 1e4}}};
    if (n == 2) place["yaw"] = 1.5708, place["upright"] = false;
    places.push_back(place);
  }
  json world = {
      {"name", k.name},
      {"furniture", k.furniture_file},
      {"robot_start", {{"xyz", {std::round(l.start.x() * 1e4) / 1e4, std::round(l.start.y() * 1e4) / 1e4, 0.0}}, {"yaw", std::round(l.start_yaw * 1e4) / 1e4}}},
      {"objects", j_objects},
      {"task", {{"name", "breakfast"}, {"from", from}, {"to", to}, {"places", places}}}};
  k.source_kind = KindName(l.pieces[0].kind);
  k.target_kind = KindName(l.pieces[1].kind);
  k.source_height = l.pieces[0].height;
  k.target_height = l.pieces[1].height;
  auto article = [](const std::string& kind) { return kind == "island" ? "an" : "a"; };
  char summary[256];
  std::snprintf(summary, sizeof summary, "%.1f x %.1f m room; bowl, cup, spoon from %s %s (%.2f m) to %s %s (%.2f m); %d obstacles, "
                "%d other pieces; %d sinks, %d drawers, %d doors in all", l.room.x(), l.room.y(), article(k.source_kind),
                k.source_kind.c_str(), k.source_height, article(k.target_kind), k.target_kind.c_str(), k.target_height, k.obstacles,
                static_cast<int>(l.pieces.size()) - 2, k.sinks, k.drawers, k.doors);
  k.summary = summary;
  world["$comment"] = "Made by `deimos world generate --seed " + std::to_string(o.seed) + "` (docs/worlds.md): " + k.summary;
  k.world_json = CompactArrays(world.dump(2)) + "\n";
  k.task_card = json{{"$comment", "A task card (docs/worlds.md): what the person is asked to do; the simulation judges it."},
                     {"name", "breakfast"},
                     {"title", "Set the breakfast table"},
                     {"text", std::string("Bowl, cup and spoon from the ") + k.source_kind + " to their places on the " + k.target_kind + "."},
                     {"objects", {"bowl", "cup", "spoon"}}}
                    .dump(2) + "\n";
  return k;
}

}  // namespace internal

Status WriteKitchen(const GeneratedKitchen& kitchen, const std::filesystem::path& dir, const std::filesystem::path& assets) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const fs::path& d : {dir, dir / "tasks", dir / "textures", dir / "objects"}) {
    fs::create_directories(d, ec);
    if (ec) return Error{ErrorCode::kIo, d.string() + ": cannot make the folder: " + ec.message()};
  }
  for (const auto& [name, text] : {std::pair{kitchen.furniture_file, &kitchen.urdf}, std::pair{kitchen.world_file, &kitchen.world_json},
                                   std::pair{std::string("tasks/breakfast.json"), &kitchen.task_card}}) {
    std::ofstream out(dir / name);
    out << *text;
    if (!out.flush()) return Error{ErrorCode::kIo, (dir / name).string() + ": cannot write"};
  }
  for (const char* texture : {"wood.png", "stone.png", "brushed.png", "tiles.png", "plaster.png"}) {
    fs::copy_file(assets / "textures" / texture, dir / "textures" / texture, fs::copy_options::overwrite_existing, ec);
    if (ec) return Error{ErrorCode::kIo, (assets / "textures" / texture).string() + ": cannot copy: " + ec.message()};
  }
  for (const char* object : {"bowl.urdf", "cup.urdf", "spoon.urdf"}) {
    fs::copy_file(assets / "objects" / object, dir / "objects" / object, fs::copy_options::overwrite_existing, ec);
    if (ec) return Error{ErrorCode::kIo, (assets / "objects" / object).string() + ": cannot copy: " + ec.message()};
  }
  return {};
}

}  // namespace deimos::sim
