#include "deimos/record/codec.h"

#include <algorithm>
#include <nlohmann/json.hpp>

namespace deimos::record::codec {

std::vector<double> PackPoses(const std::vector<Pose7>& poses) {
  std::vector<double> out;
  out.reserve(poses.size() * 7);
  for (const Pose7& p : poses) out.insert(out.end(), p.begin(), p.end());
  return out;
}

std::vector<Pose7> UnpackPoses(const std::vector<double>& v) {
  std::vector<Pose7> out;
  for (size_t k = 0; k + 7 <= v.size(); k += 7) {
    Pose7 p;
    std::copy(v.begin() + static_cast<long>(k), v.begin() + static_cast<long>(k + 7), p.begin());
    out.push_back(p);
  }
  return out;
}

std::vector<double> PackArms(const std::vector<ArmFrame>& arms) {
  std::vector<double> out;
  out.reserve(arms.size() * kArmWidth);
  for (const ArmFrame& a : arms) {
    out.push_back(a.attached ? 1 : 0);
    out.push_back(a.error);
    out.insert(out.end(), a.target.begin(), a.target.end());
    out.push_back(a.gripper);
    out.push_back(a.holding);
  }
  return out;
}

std::vector<ArmFrame> UnpackArms(const std::vector<double>& v) {
  std::vector<ArmFrame> out;
  for (size_t k = 0; k + kArmWidth <= v.size(); k += kArmWidth) {
    ArmFrame a;
    a.attached = v[k] != 0;
    a.error = v[k + 1];
    std::copy(v.begin() + static_cast<long>(k + 2), v.begin() + static_cast<long>(k + 9), a.target.begin());
    a.gripper = v[k + 9];
    a.holding = static_cast<int>(v[k + 10]);
    out.push_back(a);
  }
  return out;
}

std::string NamesJson(const std::vector<std::string>& names) { return nlohmann::json(names).dump(); }

std::vector<std::string> ParseNames(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  std::vector<std::string> out;
  if (j.is_array()) {
    for (const auto& e : j) {
      if (e.is_string()) out.push_back(e);
    }
  }
  return out;
}

EpisodeInfo UnpackInfo(const std::function<std::string(int)>& text, const std::function<double(int)>& number) {
  EpisodeInfo i;
  i.id = static_cast<std::int64_t>(number(0));
  i.robot = text(1);
  i.profile = text(2);
  i.world = text(3);
  i.task = text(4);
  i.software = text(5);
  i.rate = number(6);
  i.started = number(7);
  i.ended = number(8);
  i.complete = number(9) != 0;
  i.calibration = text(10);
  i.dofs = ParseNames(text(11));
  i.links = ParseNames(text(12));
  i.objects = ParseNames(text(13));
  i.furniture_dofs = ParseNames(text(14));
  i.arms = ParseNames(text(15));
  i.robot_urdf = text(16);
  i.frames = static_cast<std::int64_t>(number(17));
  i.events = static_cast<std::int64_t>(number(18));
  if (!i.complete) i.ended = i.started + number(19);  // as far as it got
  return i;
}

Status UnpackFrame(const std::function<std::vector<double>(int)>& blob, Frame& f, const std::string& where) {
  f.input = blob(0);
  const std::vector<double> base = blob(1);
  if (base.size() != 7) {
    return InvalidInput(where + ", tick " + std::to_string(f.tick) + ": base: expected 7 numbers, found " +
                        std::to_string(base.size()));
  }
  std::copy(base.begin(), base.end(), f.base.begin());
  f.q = blob(2);
  f.objects = UnpackPoses(blob(3));
  f.furniture_q = blob(4);
  f.arms = UnpackArms(blob(5));
  return {};
}

}  // namespace deimos::record::codec
