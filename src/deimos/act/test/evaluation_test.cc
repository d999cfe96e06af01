// The robot alone's evaluations: Wilson intervals; in one world, every condition (embodied,
// heuristic, efficiency, hands-only with its sweep) once, the same on one thread and on two;
// across worlds, every world and condition once, the same on one thread and on two.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "deimos/act/condition_evaluation.h"
#include "deimos/act/evaluation.h"
#include "deimos/act/test/worlds.h"
#include "deimos/act/world_evaluation.h"
#include "deimos/common/testing.h"
#include "deimos/session/test/kitchen.h"

namespace deimos::act {
namespace {

namespace fs = std::filesystem;
using session::testing::KitchenSession;
using testing::LowTableHighIsland;

TEST(EvaluationTest, WilsonIntervals) {
  auto [lo, hi] = Wilson(45, 50);
  EXPECT_NEAR(lo, 0.7864, 1e-3);
  EXPECT_NEAR(hi, 0.9565, 1e-3);
  auto [lo0, hi0] = Wilson(0, 10);
  EXPECT_EQ(lo0, 0.0);
  EXPECT_NEAR(hi0, 0.2775, 1e-3);
}

// The evaluation in one world, each condition's trials on the same seeds: the conditions in
// their order, hands-only the best of its sweep, efficiency's skills from 1, 3, 5 episodes; the
// same results on one thread and on two; bad conditions are named errors.
TEST(ConditionEvaluationTest, EveryConditionOnceTheSameOnOneOrTwoThreads) {
  const fs::path dir = deimos::testing::TempDir("condition_eval");
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  WorldConditionsSpec spec;
  spec.conditions = {"embodied", "heuristic", "efficiency", "hands-only"};
  spec.per_object = 2;
  spec.feet_offsets = {0.15, 0.25};
  spec.sweep_runs = 1;
  spec.trials.runs = 2;
  spec.trials.seeds = 1;
  spec.trials.jobs = 1;
  spec.work = dir / "work";
  int reported = 0;
  spec.done = [&](const ConditionSummary&, const std::vector<ConditionTrial>& trials) {
    ++reported;
    EXPECT_EQ(trials.size(), 2u);
  };
  auto one = EvaluateConditions(base->shared_robot(), base->mapping().profile(), base->sim_model().world(), spec);
  ASSERT_TRUE(one.ok()) << one.error().message;
  std::vector<std::string> names;
  for (const ConditionSummary& s : one->summaries) names.push_back(s.condition);
  EXPECT_EQ(names, (std::vector<std::string>{"embodied", "heuristic", "embodied-1", "embodied-3", "embodied-5", "hands-only"}));
  EXPECT_EQ(reported, 6);
  ASSERT_EQ(one->sweep.size(), 2u);
  EXPECT_EQ(one->sweep[0].summary.trials, 1);
  const TrialCondition& few = one->conditions[one->main[2]];
  ASSERT_EQ(few.skills.size(), 1u);
  for (const learn::ObjectSkill& o : few.skills[0].objects) EXPECT_LE(o.grasps.size(), 1u) << o.object;
  EXPECT_EQ(one->conditions[one->main[1]].base_poses, BasePoses::kHeuristic);
  for (const ConditionSummary& s : one->summaries) {
    EXPECT_EQ(s.trials, 2) << s.condition;
    EXPECT_EQ(s.errors, 0) << s.condition;
    EXPECT_EQ(s.objects, 6) << s.condition;
    EXPECT_LE(s.successes, s.objects);
    int failed = 0;
    for (const auto& [why, n] : s.failures) failed += n;
    EXPECT_EQ(failed, s.objects - s.successes) << s.condition;
    EXPECT_GE(s.fetch_median, 1) << s.condition;
  }
  EXPECT_GT(one->summaries[0].successes, 0) << "the embodied skills placed nothing";
  spec.trials.jobs = 2;
  spec.done = nullptr;
  auto two = EvaluateConditions(base->shared_robot(), base->mapping().profile(), base->sim_model().world(), spec);
  ASSERT_TRUE(two.ok()) << two.error().message;
  ASSERT_EQ(two->summaries.size(), one->summaries.size());
  for (size_t i = 0; i < one->summaries.size(); ++i) {
    EXPECT_EQ(one->summaries[i].successes, two->summaries[i].successes) << names[i];
    EXPECT_EQ(one->summaries[i].failures, two->summaries[i].failures) << names[i];
    EXPECT_EQ(one->summaries[i].fetch_median, two->summaries[i].fetch_median) << names[i];
  }
  spec.conditions = {"embodied", "bogus"};
  auto bad = EvaluateConditions(base->shared_robot(), base->mapping().profile(), base->sim_model().world(), spec);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("'bogus'"), std::string::npos) << bad.error().message;
  spec.conditions = {"rearranged"};
  auto alone = EvaluateConditions(base->shared_robot(), base->mapping().profile(), base->sim_model().world(), spec);
  ASSERT_FALSE(alone.ok());
  EXPECT_NE(alone.error().message.find("rearranged"), std::string::npos) << alone.error().message;
}

// The evaluation across worlds: per world its own demonstrations, skills and the three
// conditions (transfer left out in the first world, its source), the scripted person's
// figures; the same results on one thread and on two.
TEST(WorldEvaluationTest, EveryWorldAndConditionOnceTheSameOnOneOrTwoThreads) {
  const fs::path dir = deimos::testing::TempDir("world_eval");
  auto base = KitchenSession();
  ASSERT_TRUE(base);
  auto kitchen = LowTableHighIsland(dir / "kitchen_16");
  ASSERT_TRUE(kitchen.ok()) << kitchen.error().message;
  const std::vector<EvalWorld> worlds{{"deimos_kitchen", base->sim_model().world()}, {"kitchen_16", *kitchen}};
  WorldEvalSpec spec;
  spec.runs = 1;
  spec.per_object = 1;
  spec.work = dir / "work";
  spec.jobs = 1;
  auto one = EvaluateWorlds(base->shared_robot(), base->mapping().profile(), worlds, spec);
  ASSERT_TRUE(one.ok()) << one.error().message;
  spec.jobs = 2;
  auto two = EvaluateWorlds(base->shared_robot(), base->mapping().profile(), worlds, spec);
  ASSERT_TRUE(two.ok()) << two.error().message;
  std::vector<std::string> rows;
  for (const ConditionResult& r : one->results) rows.push_back(r.world + " " + r.condition);
  EXPECT_EQ(rows, (std::vector<std::string>{"deimos_kitchen embodied", "deimos_kitchen heuristic", "kitchen_16 embodied",
                                            "kitchen_16 transfer", "kitchen_16 heuristic"}));
  ASSERT_EQ(two->results.size(), one->results.size());
  for (size_t i = 0; i < one->results.size(); ++i) {
    EXPECT_EQ(one->results[i].runs, 1);
    EXPECT_EQ(one->results[i].objects, 3);
    EXPECT_EQ(one->results[i].successes, two->results[i].successes) << rows[i];
    EXPECT_EQ(one->results[i].failures, two->results[i].failures) << rows[i];
  }
  ASSERT_EQ(one->demos.size(), 2u);
  for (const DemoResult& d : one->demos) {
    EXPECT_EQ(d.episodes, 3) << d.world << ": one pick-and-place of each object";
    EXPECT_GE(d.placed, d.learned);
  }
  spec.conditions = {"embodied", "rearranged"};
  auto bad = EvaluateWorlds(base->shared_robot(), base->mapping().profile(), worlds, spec);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("'rearranged' is not a condition across worlds"), std::string::npos);
}

}  // namespace
}  // namespace deimos::act
