#pragma once
// What the exporters share (internal to record): frames with progress, poses as transforms.
#include <cmath>
#include <cstdint>
#include <functional>

#include "deimos/common/transform.h"
#include "deimos/record/export.h"

namespace deimos::record::internal {

// Every frame of the episode, telling `options.progress` how far it got.
inline Status EachFrame(EpisodeStore& store, const EpisodeInfo& info, const ExportOptions& options,
                 const std::function<Status(const Frame&)>& f) {
  return ForEachFrame(store, info.id, f, [&](std::int64_t done) {
    if (options.progress) options.progress(done, info.frames);
  });
}

inline RigidTransform ToTransform(const Pose7& p) {
  return MakeTransform(Eigen::Vector3d(p[0], p[1], p[2]), p[3], p[4], p[5], p[6]);
}

inline Pose7 ToPose(const RigidTransform& X) {
  const Eigen::Vector4d q = QuaternionXyzw(X);
  return {X.translation().x(), X.translation().y(), X.translation().z(), q[0], q[1], q[2], q[3]};
}

inline std::int64_t Millis(double seconds) { return static_cast<std::int64_t>(std::llround(seconds * 1000.0)); }

}  // namespace deimos::record::internal
