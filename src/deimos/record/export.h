#pragma once
/// @file
/// Episodes in the forms robot-learning people use (docs/recording.md): a KnowRob NEEM folder
/// (mongodump BSON: tf, SOMA/DUL triples, annotations, meta.json) and HDF5 in the robomimic
/// layout, and JSON lines. The record module knows no kinematics: the caller passes the link
/// and tool poses. NEEM: neem.cc (its SOMA/DUL classes: ontology.cc), HDF5: hdf5.cc, JSON lines:
/// jsonl.cc; the pick-and-places they share: pick_and_place.h.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/record/pick_and_place.h"
#include "deimos/record/store.h"

namespace deimos::record {

struct ExportOptions {
  /// Told the frames done so far and the episode's total (for a progress bar).
  std::function<void(std::int64_t done, std::int64_t total)> progress;
  /// The world pose of every robot link for a frame, in EpisodeInfo::links order; with
  /// `link_parents` (each link's parent index, -1 for the root). Empty: no robot links.
  std::function<std::vector<Pose7>(const Frame&)> link_poses;
  std::vector<int> link_parents;
  /// Each arm's tool centre in the world for a frame (EpisodeInfo::arms order). Empty: none.
  std::function<std::vector<Pose7>(const Frame&)> tool_poses;
  /// NEEM tf: a transform is logged again only when it moved this much since it was last
  /// logged (KnowRob's tf logger defaults: 1 mm, 0.001 rad); 0 logs every frame.
  double tf_distance = 0.001, tf_angle = 0.001;
  std::string world_frame = "map";
  std::string software = "deimos";
};

/// What a NEEM export wrote.
struct NeemSummary {
  std::int64_t tf_documents = 0, triples = 0, annotations = 0, actions = 0;
};

/// Writes `dir`/{meta.json, tf/roslog/tf.bson, triples/roslog/triples.bson,
/// annotations/roslog/annotations.bson} (each .bson with its mongodump .metadata.json), ready
/// for `mongorestore`. Errors: the episode does not exist, a file cannot be written.
Result<NeemSummary> ExportNeem(EpisodeStore& store, std::int64_t episode, const std::filesystem::path& dir,
                               const ExportOptions& options);

/// Writes the episodes as data/demo_0, demo_1, ... of one HDF5 file in the robomimic layout:
/// actions, states, rewards, dones and obs/ per demo; data's attributes total and env_args.
Status ExportHdf5(EpisodeStore& store, const std::vector<std::int64_t>& episodes, const std::filesystem::path& file,
                  const ExportOptions& options);

/// Writes an episode as JSON lines to `out` (docs/recording.md): one `episode` object, one
/// `event` per event, one `frame` per frame (with `links`, each link's world pose by name, when
/// `options.link_poses` is set), then one `pick_and_place` per pick-and-place. Errors: the
/// episode does not exist, a frame cannot be read (what was written stays written).
Status ExportJsonLines(EpisodeStore& store, std::int64_t episode, std::ostream& out, const ExportOptions& options = {});

}  // namespace deimos::record
