#include "deimos/learn/skill_model.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace deimos::learn {

using json = nlohmann::json;

double PlanarGaussian::Distance2(const Planar& p) const {
  Eigen::Matrix3d C;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C(i, j) = covariance[i][j];
  C += Eigen::Vector3d(1e-4, 1e-4, 1e-3).asDiagonal();
  const Eigen::Vector3d d(p[0] - mean[0], p[1] - mean[1], std::remainder(p[2] - mean[2], 2 * M_PI));
  return d.dot(C.ldlt().solve(d));
}

PlanarGaussian Fit(const std::vector<Planar>& poses) {
  PlanarGaussian g;
  g.samples = static_cast<int>(poses.size());
  if (poses.empty()) return g;
  double s = 0, c = 0;
  for (const Planar& p : poses) {
    g.mean[0] += p[0] / poses.size();
    g.mean[1] += p[1] / poses.size();
    s += std::sin(p[2]);
    c += std::cos(p[2]);
  }
  g.mean[2] = std::atan2(s, c);
  for (const Planar& p : poses) {
    const double d[3] = {p[0] - g.mean[0], p[1] - g.mean[1], std::remainder(p[2] - g.mean[2], 2 * M_PI)};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) g.covariance[i][j] += d[i] * d[j] / std::max<size_t>(1, poses.size() - 1);
  }
  return g;
}

const ObjectSkill* SkillModel::Find(const std::string& object) const {
  for (const ObjectSkill& o : objects) {
    if (o.object == object) return &o;
  }
  return nullptr;
}

namespace {

json PoseJson(const RigidTransform& X) {
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d& p = X.translation();
  return json::array({p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()});
}

json GaussianJson(const PlanarGaussian& g) {
  json cov = json::array();
  for (const auto& row : g.covariance) cov.push_back(json::array({row[0], row[1], row[2]}));
  return {{"mean", g.mean}, {"covariance", cov}, {"samples", g.samples}};
}

}  // namespace

std::string ToJson(const SkillModel& model) {
  json j = {{"format", "deimos-skills/1"}, {"robot", model.robot}, {"source", model.source}};
  json rejected = json::object();
  for (const auto& [why, n] : model.report.rejected) rejected[why] = n;
  json worlds = json::object(), left_out = json::object();
  for (const auto& [name, n] : model.report.worlds) worlds[name] = n;
  for (const auto& [why, n] : model.report.episodes_left_out) left_out[why] = n;
  j["report"] = {{"episodes", model.report.episodes},
                 {"pick_and_places", model.report.pick_and_places},
                 {"accepted", model.report.accepted},
                 {"rejected", rejected},
                 {"worlds", worlds},
                 {"episodes_left_out", left_out}};
  json objects = json::array();
  for (const ObjectSkill& o : model.objects) {
    json grasps = json::array(), places = json::array();
    for (const GraspCandidate& g : o.grasps) {
      grasps.push_back({{"base", g.base},
                        {"torso", g.torso},
                        {"arm", g.arm},
                        {"tool", PoseJson(g.X_OC)},
                        {"approach", {g.approach.x(), g.approach.y(), g.approach.z()}},
                        {"lift", g.lift},
                        {"surface", std::isfinite(g.surface) ? json(g.surface) : json()},
                        {"episode", g.episode}});
    }
    for (const PlaceCandidate& p : o.places) {
      places.push_back({{"base", p.base}, {"torso", p.torso}, {"arm", p.arm}, {"error", p.error},
                        {"surface", std::isfinite(p.surface) ? json(p.surface) : json()}, {"episode", p.episode}});
    }
    objects.push_back({{"object", o.object},
                       {"lying", o.lying},
                       {"grasps", grasps},
                       {"places", places},
                       {"grasp_base", GaussianJson(o.grasp_base)},
                       {"place_base", GaussianJson(o.place_base)}});
  }
  j["objects"] = objects;
  return j.dump(1);
}

Result<SkillModel> ParseSkills(const std::string& text, const std::filesystem::path& source) {
  const std::string file = source.string();
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return InvalidInput(file + ": not a JSON object");
  if (!j.contains("format") || j["format"] != "deimos-skills/1") return InvalidInput(file + ": format: expected \"deimos-skills/1\"");
  auto err = [&](const std::string& f, const std::string& why) { return InvalidInput(file + ": " + f + ": " + why); };
  // Fields of the wrong type read as absent (the value's default) where nothing depends on them.
  auto text_of = [](const json& o, const char* key) {
    return o.is_object() && o.contains(key) && o[key].is_string() ? o[key].get<std::string>() : std::string();
  };
  auto integer = [](const json& o, const char* key) -> std::int64_t {
    return o.is_object() && o.contains(key) && o[key].is_number_integer() ? o[key].get<std::int64_t>() : 0;
  };
  auto numbers = [](const json& v, size_t n, double* out) {
    if (!v.is_array() || v.size() != n) return false;
    for (size_t i = 0; i < n; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) return false;
      out[i] = v[i].get<double>();
    }
    return true;
  };
  auto number = [](const json& o, const char* key, double& out) {
    if (!o.contains(key)) return true;
    if (!o[key].is_number() || !std::isfinite(o[key].get<double>())) return false;
    out = o[key].get<double>();
    return true;
  };
  auto optional_number = [&](const json& o, const char* key, double& out) {  // absent or null: stays NaN
    return !o.contains(key) || o[key].is_null() || number(o, key, out);
  };
  auto gaussian = [&](const json& v, PlanarGaussian& g) {
    if (!v.is_object() || !numbers(v.value("mean", json()), 3, g.mean.data())) return false;
    const json cov = v.value("covariance", json());
    if (!cov.is_array() || cov.size() != 3) return false;
    for (int i = 0; i < 3; ++i) {
      if (!numbers(cov[i], 3, g.covariance[i].data())) return false;
    }
    g.samples = static_cast<int>(std::clamp<std::int64_t>(integer(v, "samples"), 0, 1 << 30));
    return true;
  };
  SkillModel m;
  m.robot = text_of(j, "robot");
  m.source = text_of(j, "source");
  if (!j.contains("objects") || !j["objects"].is_array()) return err("objects", "expected an array");
  for (size_t i = 0; i < j["objects"].size(); ++i) {
    const json& o = j["objects"][i];
    const std::string f = "objects[" + std::to_string(i) + "]";
    if (!o.is_object() || !o.contains("object") || !o["object"].is_string()) return err(f + ".object", "expected a name");
    ObjectSkill s;
    s.object = o["object"];
    if (o.contains("lying") && !o["lying"].is_boolean()) return err(f + ".lying", "expected true or false");
    s.lying = o.contains("lying") && o["lying"].get<bool>();
    const json grasps = o.value("grasps", json()), places = o.value("places", json());
    if (!grasps.is_array()) return err(f + ".grasps", "expected an array");
    if (!places.is_array()) return err(f + ".places", "expected an array");
    for (size_t k = 0; k < grasps.size(); ++k) {
      const json& g = grasps[k];
      const std::string gf = f + ".grasps[" + std::to_string(k) + "]";
      GraspCandidate c;
      double tool[7], approach[3];
      if (!g.is_object() || !numbers(g.value("base", json()), 3, c.base.data())) return err(gf + ".base", "expected [x, y, yaw]");
      if (!numbers(g.value("tool", json()), 7, tool)) return err(gf + ".tool", "expected [x, y, z, qx, qy, qz, qw]");
      if (!numbers(g.value("approach", json()), 3, approach)) return err(gf + ".approach", "expected [x, y, z]");
      if (!number(g, "torso", c.torso)) return err(gf + ".torso", "expected a number");
      if (!number(g, "lift", c.lift)) return err(gf + ".lift", "expected a number");
      if (!g.contains("arm") || !g["arm"].is_string()) return err(gf + ".arm", "expected an arm name");
      c.arm = g["arm"];
      const double qn = std::sqrt(tool[3] * tool[3] + tool[4] * tool[4] + tool[5] * tool[5] + tool[6] * tool[6]);
      if (qn < 1e-6) return err(gf + ".tool", "the quaternion is zero");
      c.X_OC = MakeTransform(Eigen::Vector3d(tool[0], tool[1], tool[2]), tool[3] / qn, tool[4] / qn, tool[5] / qn, tool[6] / qn);
      c.approach = Eigen::Vector3d(approach[0], approach[1], approach[2]);
      if (c.approach.norm() < 1e-6) return err(gf + ".approach", "the direction is zero");
      c.approach.normalize();
      if (!optional_number(g, "surface", c.surface)) return err(gf + ".surface", "expected a number (m) or null");
      c.episode = integer(g, "episode");
      s.grasps.push_back(c);
    }
    for (size_t k = 0; k < places.size(); ++k) {
      const json& p = places[k];
      const std::string pf = f + ".places[" + std::to_string(k) + "]";
      PlaceCandidate c;
      if (!p.is_object() || !numbers(p.value("base", json()), 3, c.base.data())) return err(pf + ".base", "expected [x, y, yaw]");
      if (!number(p, "torso", c.torso)) return err(pf + ".torso", "expected a number");
      if (!number(p, "error", c.error)) return err(pf + ".error", "expected a number");
      c.arm = text_of(p, "arm");
      if (!optional_number(p, "surface", c.surface)) return err(pf + ".surface", "expected a number (m) or null");
      c.episode = integer(p, "episode");
      s.places.push_back(c);
    }
    if (o.contains("grasp_base") && !gaussian(o["grasp_base"], s.grasp_base)) return err(f + ".grasp_base", "expected {mean, covariance}");
    if (o.contains("place_base") && !gaussian(o["place_base"], s.place_base)) return err(f + ".place_base", "expected {mean, covariance}");
    m.objects.push_back(std::move(s));
  }
  if (j.contains("report") && j["report"].is_object()) {
    const json& r = j["report"];
    m.report.episodes = static_cast<int>(std::clamp<std::int64_t>(integer(r, "episodes"), 0, 1 << 30));
    m.report.pick_and_places = static_cast<int>(std::clamp<std::int64_t>(integer(r, "pick_and_places"), 0, 1 << 30));
    m.report.accepted = static_cast<int>(std::clamp<std::int64_t>(integer(r, "accepted"), 0, 1 << 30));
    for (auto [field, counts] : {std::pair{"rejected", &m.report.rejected}, std::pair{"worlds", &m.report.worlds},
                                 std::pair{"episodes_left_out", &m.report.episodes_left_out}}) {
      if (!r.contains(field) || !r[field].is_object()) continue;
      for (auto& [k, v] : r[field].items()) {
        if (v.is_number_integer()) (*counts)[k] = static_cast<int>(std::clamp<std::int64_t>(v.get<std::int64_t>(), 0, 1 << 30));
      }
    }
  }
  return m;
}

Result<SkillModel> LoadSkills(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return NotFound(path.string() + ": cannot read the skill model");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseSkills(ss.str(), path);
}

}  // namespace deimos::learn
