#pragma once
/// @file
/// A task's leaderboard from the store (docs/recording.md, "Outcome and score"): per pseudonym,
/// the best of its successful episodes of the task (judged by the simulation), fastest first;
/// fewer detaches, collisions and drops break a tie. Plain data over EpisodeInfo: any store.

#include <cstdint>
#include <string>
#include <vector>

#include "deimos/record/episode.h"

namespace deimos::record {

struct LeaderboardRow {
  std::string player;  ///< the pseudonym ("" for episodes without one: they count, under no name)
  double seconds = 0;  ///< the best time
  int detaches = 0, collisions = 0, drops = 0;  ///< of that best episode
  std::int64_t episode = 0;                     ///< the best episode
  int successes = 0, attempts = 0;              ///< the player's judged episodes of the task
};

/// The rows for `task` (an episode's task label), best first. Episodes whose score does not
/// read (not JSON, no time) count as attempts, never as a best.
std::vector<LeaderboardRow> Leaderboard(const std::vector<EpisodeInfo>& episodes, const std::string& task);

/// The same as JSON: {"task", "rows": [{"rank", "player", "seconds", "detaches", "collisions",
/// "drops", "episode", "successes", "attempts"}]}.
std::string LeaderboardJson(const std::vector<LeaderboardRow>& rows, const std::string& task);

}  // namespace deimos::record
