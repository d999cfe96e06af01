// deimos bench record: how fast frames of the PR2 in its kitchen (39 DOFs, 99 links derived by
// FK, three objects, two arms) go into the SQLite episode file, as a multiple of the 90 Hz a
// session needs, and how many bytes a minute of episode takes.
#include <unistd.h>

#include <iomanip>
#include <iostream>

#include "bench_common.h"
#include "deimos/embody/profile.h"
#include "deimos/embody/script.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/record/store.h"
#include "deimos/server/recording.h"

namespace deimos::app {

namespace fs = std::filesystem;

int BenchRecord(const BenchArgs& args, const fs::path&) {
  const fs::path data = DataDir();
  Diagnostics d;
  auto session = server::Session::Load(data / "robots/pr2/pr2.urdf", data / "profiles/pr2.json",
                                       data / "worlds/kitchen/kitchen.json", {}, d);
  if (!session.ok()) {
    std::cerr << "deimos bench record: " << session.error().message << "\n";
    return 1;
  }
  auto script = embody::LoadScript(data / "worlds/kitchen/scripts/cup_to_island.json",
                                   (*session)->sim_model().world().X_WB_start);
  if (!script.ok()) {
    std::cerr << "deimos bench record: " << script.error().message << "\n";
    return 1;
  }
  // The frames and events of a real episode, made once.
  std::vector<record::Frame> frames;
  std::vector<std::vector<record::EventRecord>> events;
  while (!script->op->done()) {
    const embody::OperatorInput& in = script->op->Next();
    (*session)->Tick(in);
    frames.push_back(server::FrameOf(**session, in));
    events.push_back(server::EventsOf(**session));
  }
  const fs::path dir = fs::temp_directory_path() / ("deimos_bench_record_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "episodes.db";
  auto store = record::OpenSqliteStore(file);
  if (!store.ok()) {
    std::cerr << "deimos bench record: " << store.error().message << "\n";
    return 1;
  }
  auto id = (*store)->BeginEpisode(server::EpisodeInfoOf(**session, "bench", "deimos"));
  // As the recorder writes: a commit every 0.25 s of episode (22 frames), as fast as it goes.
  const double seconds = args.seconds > 0 ? args.seconds : 5;
  const auto start = BenchClock::now();
  std::int64_t written = 0, tick = 0;
  std::vector<record::Frame> batch;
  std::vector<record::EventRecord> batch_events;
  while (Seconds(BenchClock::now() - start) < seconds) {
    batch.clear();
    batch_events.clear();
    for (int k = 0; k < 22; ++k, ++tick) {
      record::Frame f = frames[tick % frames.size()];
      f.tick = tick + 1;
      batch.push_back(std::move(f));
      for (const auto& e : events[tick % frames.size()]) batch_events.push_back(e);
    }
    if (Status s = (*store)->Append(*id, batch, batch_events); !s.ok()) {
      std::cerr << "deimos bench record: " << s.error().message << "\n";
      return 1;
    }
    written += static_cast<std::int64_t>(batch.size());
  }
  const double elapsed = Seconds(BenchClock::now() - start);
  (void)(*store)->EndEpisode(*id, 0);
  store->reset();
  const double episode_minutes = written / 90.0 / 60.0;
  std::error_code ec;
  double bytes = static_cast<double>(fs::file_size(file, ec));
  if (fs::exists(fs::path(file.string() + "-wal"))) bytes += static_cast<double>(fs::file_size(fs::path(file.string() + "-wal"), ec));
  const double fps = written / elapsed;
  fs::remove_all(dir, ec);
  if (args.json) {
    Json j = {{"area", "record"}, {"store", "sqlite"}, {"frames", written}, {"seconds", elapsed}, {"frames_per_s", fps},
              {"realtime_factor", fps / 90.0}, {"mb_per_episode_minute", bytes / 1e6 / episode_minutes}};
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::cout << std::fixed << std::setprecision(1)
            << "deimos bench record: frames of the PR2 in its kitchen (39 DOFs, 3 objects, 2 arms, events) into SQLite, "
               "a commit per 22 frames (0.25 s of episode), " << elapsed << " s\n"
            << "(the 2020 reference logged raw poses to JSON files and imported them into MongoDB afterwards; no figures)\n\n"
            << "sqlite      " << std::setprecision(0) << fps << " frames/s = " << std::setprecision(0) << fps / 90.0
            << " x the 90 Hz a session needs;  " << std::setprecision(1) << bytes / 1e6 / episode_minutes
            << " MB per minute of episode\n"
            << "postgresql  not built yet\n";
  return 0;
}

}  // namespace deimos::app
