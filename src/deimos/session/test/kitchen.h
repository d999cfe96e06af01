#pragma once
// What the session and server tests share: the project's PR2 in the project's kitchen, and a
// scripted kitchen episode recorded from it.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "deimos/common/testing.h"
#include "deimos/embody/script.h"
#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/session/recording.h"
#include "deimos/session/session.h"
#include "deimos/session/tick.h"
#include "deimos/sim/kitchen_generator.h"

namespace deimos::session::testing {

// The generated kitchen of `seed`, written into `dir` and loaded.
inline Result<sim::WorldModel> GeneratedKitchen(std::uint64_t seed, const std::filesystem::path& dir) {
  sim::KitchenOptions o;
  o.seed = seed;
  auto k = sim::GenerateKitchen(o);
  if (!k.ok()) return k.error();
  if (Status s = sim::WriteKitchen(*k, dir, deimos::testing::SourceDir() / "worlds/kitchen"); !s.ok()) return s.error();
  Diagnostics d;
  return LoadWorld(dir / k->world_file, {}, d);
}

/// The project's PR2, its profile and the project's kitchen (fails the test if they do not load,
/// or load with any warning: the project's own models must be clean).
inline std::unique_ptr<Session> KitchenSession() {
  Diagnostics d;
  const std::filesystem::path src = deimos::testing::SourceDir();
  auto session = Session::Load(src / "robots/pr2/pr2.urdf", src / "profiles/pr2.json", src / "worlds/kitchen/kitchen.json", {}, d);
  EXPECT_TRUE(session.ok()) << session.error().message;
  EXPECT_TRUE(d.empty()) << d.Format();
  return session.ok() ? std::move(session).value() : nullptr;
}

/// Runs worlds/kitchen/scripts/SCRIPT.json through `session`, adding every tick's frame and
/// events to `recorder`; `each(events)` is called after every tick with that tick's events.
/// Fails the test (and runs nothing) if the script does not load.
inline void RecordScript(Session& session, const std::string& script, record::Recorder& recorder,
                         const std::function<void(const std::vector<record::EventRecord>&)>& each = {}) {
  auto s = embody::LoadScript(deimos::testing::SourceDir() / ("worlds/kitchen/scripts/" + script + ".json"),
                              session.sim_model().world().X_WB_start);
  ASSERT_TRUE(s.ok()) << s.error().message;
  ScriptCommander commander(*s->op);
  Run(session, commander, &recorder, [&](const Session& done, const Command&) {
    if (each) each(EventsOf(done));
  });
}

}  // namespace deimos::session::testing
