#include "deimos/record/leaderboard.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <nlohmann/json.hpp>

namespace deimos::record {

namespace {

// Best first: the fastest, then the fewest detaches, collisions and drops, then the earliest.
auto Rank(const LeaderboardRow& r) { return std::make_tuple(r.seconds, r.detaches + r.collisions + r.drops, r.episode); }

}  // namespace

std::vector<LeaderboardRow> Leaderboard(const std::vector<EpisodeInfo>& episodes, const std::string& task) {
  std::map<std::string, LeaderboardRow> by_player;
  for (const EpisodeInfo& e : episodes) {
    if (e.task != task || e.outcome.empty()) continue;
    LeaderboardRow& row = by_player[e.player];
    row.player = e.player;
    ++row.attempts;
    if (e.outcome != "success") continue;
    const nlohmann::json score = nlohmann::json::parse(e.score, nullptr, false);
    if (!score.is_object() || !score.contains("seconds") || !score["seconds"].is_number()) continue;
    const double seconds = score["seconds"];
    if (!std::isfinite(seconds)) continue;
    auto count = [&](const char* key) { return score.contains(key) && score[key].is_number_integer() ? score[key].get<int>() : 0; };
    LeaderboardRow candidate = row;
    candidate.seconds = seconds;
    candidate.detaches = count("detaches");
    candidate.collisions = count("collisions");
    candidate.drops = count("drops");
    candidate.episode = e.id;
    ++candidate.successes;
    if (row.successes == 0 || Rank(candidate) < Rank(row)) {
      row = candidate;
    } else {
      ++row.successes;
    }
  }
  std::vector<LeaderboardRow> rows;
  for (auto& [player, row] : by_player) {
    if (row.successes > 0) rows.push_back(row);
  }
  std::sort(rows.begin(), rows.end(), [](const LeaderboardRow& a, const LeaderboardRow& b) { return Rank(a) < Rank(b); });
  return rows;
}

std::string LeaderboardJson(const std::vector<LeaderboardRow>& rows, const std::string& task) {
  nlohmann::json out = nlohmann::json::array();
  int rank = 0;
  for (const LeaderboardRow& r : rows) {
    out.push_back({{"rank", ++rank},
                   {"player", r.player},
                   {"seconds", r.seconds},
                   {"detaches", r.detaches},
                   {"collisions", r.collisions},
                   {"drops", r.drops},
                   {"episode", r.episode},
                   {"successes", r.successes},
                   {"attempts", r.attempts}});
  }
  return nlohmann::json{{"task", task}, {"rows", out}}.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace deimos::record
