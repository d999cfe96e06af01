#pragma once
/// @file
/// What the HTML reports of `deimos eval --report` share: a rate's bar with its Wilson interval,
/// a world's top view (its furniture, the task's places, where the people stood, where the robot
/// stood or was turned away, where the objects ended), and the report across worlds (a row per
/// world and condition, the pooled rows, a top view per world).

#include <string>
#include <vector>

#include "cli_common.h"
#include "deimos/act/world_evaluation.h"

namespace deimos::app {

/// The page's head: its title, its style and its heading.
std::string ReportHead(const std::string& title);
/// A rate as RateJson writes it, as a bar: the rate filled, the 95 % Wilson interval bracketed.
std::string RateBar(const Json& rate);

/// What a top view draws over a world's furniture.
struct TopView {
  const sim::WorldModel* world = nullptr;
  std::vector<Eigen::Vector2d> people;  ///< where the people stood at the grasps (blue)
  std::vector<act::TriedPose> tried;    ///< base poses the robot stood at (green) or turned away from (red)
  std::vector<Eigen::Vector3d> ends;    ///< where the objects ended (black)
};
/// The top view as an SVG element, framed on what it draws, at most `max_px` wide or high.
std::string TopViewSvg(const TopView& view, double max_px = 560);

/// The report across worlds at `path`: `rows` (eval_worlds' per world and condition JSON, with
/// its "demos"), `pooled` (its pooled lines), and a top view per world of the tries and ends of
/// every condition there. Errors: a file that cannot be written.
Status WriteWorldsReport(const std::string& path, const std::vector<act::EvalWorld>& worlds,
                         const act::WorldEvaluation& eval, const std::vector<Json>& rows, const std::vector<Json>& pooled);

}  // namespace deimos::app
