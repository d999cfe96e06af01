#include "deimos/act/evaluation.h"

#include <chrono>
#include <cmath>

#include "deimos/record/recorder.h"
#include "deimos/session/demonstrations.h"
#include "deimos/session/recording.h"
#include "deimos/session/task_judge.h"

namespace deimos::act {

std::pair<double, double> Wilson(int k, int n) {
  if (n <= 0) return {0.0, 1.0};
  const double z = 1.959963984540054, p = static_cast<double>(k) / n;
  const double d = 1 + z * z / n;
  const double c = (p + z * z / (2 * n)) / d;
  const double h = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / d;
  return {std::max(0.0, c - h), std::min(1.0, c + h)};
}

Result<Trial> RunTrial(std::shared_ptr<const model::RobotModel> robot, const embody::RobotProfile& profile,
                       const sim::WorldModel& world, const learn::SkillModel& skills, const TrialSpec& spec) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!world.task) return InvalidInput("world '" + world.name + "' has no task");
  const sim::WorldModel w = session::Scatter(world, spec.seed, spec.jitter);
  session::SessionOptions so;
  so.sim.sleep = spec.sleep;
  auto created = session::Session::Create(robot, profile, w, so);
  if (!created.ok()) return created.error();
  session::Session& s = **created;
  ExecutorOptions eo = spec.options;
  eo.seed = spec.seed;
  auto executor = Executor::Create(s, skills, eo);
  if (!executor.ok()) return executor.error();
  std::unique_ptr<record::Recorder> recorder;
  if (!spec.record.empty()) {
    recorder = record::Recorder::Open(spec.record, session::EpisodeInfoOf(s, w.task->name + "-robot", "deimos act"));
  }
  RunTask(s, **executor, recorder.get(), spec.max_seconds);
  // Then 1 s more, the robot still: what stays where it is was put down.
  session::HoldCommander hold(static_cast<int>(std::ceil(s.rate())));
  session::Run(s, hold, recorder.get());

  Trial t;
  t.seed = spec.seed;
  t.events = (*executor)->events();
  t.collision_checks = (*executor)->collision_checks();
  t.slept = s.world().steps() > 0 ? static_cast<double>(s.world().slept_steps()) / s.world().steps() : 0.0;
  const sim::WorldState& ws = s.world();
  const sim::Task& task = *w.task;
  for (const ActEvent& e : t.events) {
    if (e.what == "collision") ++t.collisions;
    if (e.what == "base_pose" || e.what == "base_rejected") {
      t.tried.push_back({e.object, e.stage, e.x, e.y, e.yaw, e.what == "base_pose"});
    }
  }
  t.full = true;
  for (const sim::Placement& place : task.places) {
    if (!eo.objects.empty() && std::find(eo.objects.begin(), eo.objects.end(), place.object) == eo.objects.end()) continue;
    ObjectOutcome o;
    o.object = place.object;
    const ObjectRun* run = nullptr;
    for (const ObjectRun& r : (*executor)->runs()) {
      if (r.object == place.object) run = &r;
    }
    if (run) {
      o.fetch_candidates = run->fetch_candidates;
      o.deliver_candidates = run->deliver_candidates;
      o.ik_calls = run->ik_calls;
      o.plan_seconds = run->plan_seconds;
      o.sim_seconds = run->sim_end - run->sim_start;
      o.wall_seconds = run->wall_seconds;
    }
    // The simulation's verdict; a run that failed keeps the executor's reason.
    const session::PlacementVerdict v = session::JudgePlacement(s, place);
    o.end = v.end;
    o.distance = v.distance;
    o.tilt = v.tilt;
    std::string why;
    if (!run || !run->failure.empty()) {
      o.stage = run ? run->failure_stage : "fetch";
      why = run ? run->failure : "not attempted";
    } else {
      why = v.reason;
    }
    if (!why.empty() && o.stage.empty()) o.stage = "deliver";
    o.reason = why;
    o.success = why.empty();
    t.full = t.full && o.success;
    t.objects.push_back(o);
  }
  t.sim_seconds = ws.time();
  if (recorder) {
    Status finished = recorder->Finish(ws.time());
    if (!finished.ok()) return finished.error();
    t.episode = recorder->episode();
  }
  t.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

}  // namespace deimos::act
