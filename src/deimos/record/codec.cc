#include "deimos/record/codec.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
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

size_t InvalidUtf8At(std::string_view text) {
  const auto* b = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    if (len == 0 || i + len > n) return i;
    for (size_t k = 1; k < len; ++k) {
      if ((b[i + k] & 0xC0) != 0x80) return i;
    }
    if (len == 2 && c < 0xC2) return i;                                       // overlong
    if (len == 3 && ((c == 0xE0 && b[i + 1] < 0xA0) || (c == 0xED && b[i + 1] >= 0xA0))) return i;  // overlong, surrogate
    if (len == 4 && ((c == 0xF0 && b[i + 1] < 0x90) || c > 0xF4 || (c == 0xF4 && b[i + 1] >= 0x90))) return i;
    i += len;
  }
  return std::string_view::npos;
}

Result<EpisodeInfo> UnpackInfo(const std::function<std::string(int)>& text, const std::function<double(int)>& number,
                               const std::string& where) {
  static const char* kColumns[] = {"id",     "robot",          "profile", "world",      "task",   "software", "rate",
                                   "started", "ended",         "complete", "calibration", "dofs", "links",    "objects",
                                   "furniture_dofs", "arms",   "robot_urdf", "frames",  "events", "last t",
                                   "player", "outcome",        "score", "world_file", "world_hash"};
  EpisodeInfo i;
  i.id = static_cast<std::int64_t>(number(0));
  const std::string at = where + ": episode " + std::to_string(i.id);
  std::optional<Error> error;
  auto get_text = [&](int c) {
    std::string v = text(c);
    if (error) return v;
    if (const size_t bad = InvalidUtf8At(v); bad != std::string_view::npos) {
      char byte[8];
      std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(v[bad]));
      error = InvalidInput(at + ", column " + kColumns[c] + ": not valid UTF-8 (byte " + byte + " at offset " +
                           std::to_string(bad) + ")");
    }
    return v;
  };
  auto get_number = [&](int c) {
    const double v = number(c);
    if (!error && !std::isfinite(v)) error = InvalidInput(at + ", column " + std::string(kColumns[c]) + ": not a finite number");
    return v;
  };
  auto get_names = [&](int c) {
    const std::string v = get_text(c);
    if (error) return std::vector<std::string>{};
    const nlohmann::json j = nlohmann::json::parse(v, nullptr, false);
    if (!j.is_array() || !std::all_of(j.begin(), j.end(), [](const nlohmann::json& e) { return e.is_string(); })) {
      error = InvalidInput(at + ", column " + std::string(kColumns[c]) + ": expected a JSON array of names");
      return std::vector<std::string>{};
    }
    return j.get<std::vector<std::string>>();
  };
  i.robot = get_text(1);
  i.profile = get_text(2);
  i.world = get_text(3);
  i.task = get_text(4);
  i.software = get_text(5);
  i.rate = get_number(6);
  i.started = get_number(7);
  i.ended = get_number(8);
  i.complete = get_number(9) != 0;
  i.calibration = get_text(10);
  i.dofs = get_names(11);
  i.links = get_names(12);
  i.objects = get_names(13);
  i.furniture_dofs = get_names(14);
  i.arms = get_names(15);
  i.robot_urdf = get_text(16);
  i.frames = static_cast<std::int64_t>(number(17));
  i.events = static_cast<std::int64_t>(number(18));
  if (!i.complete) i.ended = i.started + get_number(19);  // as far as it got
  i.player = get_text(20);
  i.outcome = get_text(21);
  i.score = get_text(22);
  i.world_file = get_text(23);
  i.world_hash = get_text(24);
  if (error) return *error;
  return i;
}

Status UnpackFrame(const std::function<BlobView(int)>& blob, Frame& f, const std::string& where) {
  static const char* kColumns[] = {"input", "base", "q", "objects", "furniture_q", "arms"};
  const std::string at = where + ", tick " + std::to_string(f.tick);
  std::vector<double> v[6];
  for (int k = 0; k < 6; ++k) {
    const BlobView b = blob(k);
    if (b.bytes % sizeof(double) != 0) {
      return InvalidInput(at + ": " + kColumns[k] + ": " + std::to_string(b.bytes) +
                          " bytes, not a whole number of doubles (truncated?)");
    }
    v[k].resize(b.bytes / sizeof(double));
    if (b.bytes) std::memcpy(v[k].data(), b.data, b.bytes);
    for (size_t e = 0; e < v[k].size(); ++e) {
      if (!std::isfinite(v[k][e])) {
        return InvalidInput(at + ": " + kColumns[k] + "[" + std::to_string(e) + "] is not a finite number");
      }
    }
  }
  if (v[1].size() != 7) {
    return InvalidInput(at + ": base: expected 7 numbers, found " + std::to_string(v[1].size()));
  }
  if (v[3].size() % 7 != 0) {
    return InvalidInput(at + ": objects: " + std::to_string(v[3].size()) + " numbers, not whole poses of 7");
  }
  if (v[5].size() % kArmWidth != 0) {
    return InvalidInput(at + ": arms: " + std::to_string(v[5].size()) + " numbers, not whole arms of " +
                        std::to_string(kArmWidth));
  }
  f.input = std::move(v[0]);
  std::copy(v[1].begin(), v[1].end(), f.base.begin());
  f.q = std::move(v[2]);
  f.objects = UnpackPoses(v[3]);
  f.furniture_q = std::move(v[4]);
  f.arms = UnpackArms(v[5]);
  return {};
}

}  // namespace deimos::record::codec
