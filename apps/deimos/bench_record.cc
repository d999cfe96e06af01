// deimos bench record: how fast frames of the PR2 in its kitchen (39 DOFs, 99 links derived by
// FK, three objects, two arms) go into the SQLite episode file, as a multiple of the 90 Hz a
// session needs, and how many bytes a minute of episode takes.
#include <unistd.h>

#include <cstdio>
#include <iomanip>
#include <iostream>

#include "bench_common.h"
#include "deimos/embody/profile.h"
#include "deimos/embody/script.h"
#include "deimos/model/urdf_loader.h"
#include "deimos/record/store.h"
#include "deimos/session/recording.h"
#include "deimos/session/tick.h"

namespace deimos::app {

namespace fs = std::filesystem;

int BenchRecord(const BenchArgs& args, const fs::path&) {
  const fs::path data = DataDir();
  Diagnostics d;
  auto session = session::Session::Load(data / "robots/pr2/pr2.urdf", data / "profiles/pr2.json",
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
  session::ScriptCommander commander(*script->op);
  session::Run(**session, commander, nullptr, [&](const session::Session& s, const session::Command& command) {
    frames.push_back(session::FrameOf(s, command.input));
    events.push_back(session::EventsOf(s));
  });
  const fs::path dir = fs::temp_directory_path() / ("deimos_bench_record_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "episodes.db";
  // PostgreSQL: the given database, or a throw-away cluster of scripts/postgres.
  std::string pg = args.db;
  std::string pg_note;
  if (pg.empty()) {
    const fs::path script = data / "scripts/postgres";
    if (fs::exists(script)) {
      // The URL is the script's last line on stdout; its complaints go to our stderr as they are.
      FILE* p = ::popen((script.string() + " start bench").c_str(), "r");
      char line[512] = {0};
      while (p && std::fgets(line, sizeof line, p)) pg = line;
      while (!pg.empty() && (pg.back() == '\n' || pg.back() == ' ')) pg.pop_back();
      if (!p || ::pclose(p) != 0 || pg.empty()) {
        pg_note = script.string() + " start bench failed (its messages are above)";
        pg.clear();
      }
    } else {
      pg_note = "no server: give --db postgresql://...";
    }
  }
  const double seconds = args.seconds > 0 ? args.seconds : 5;
  struct Figures {
    std::string store;
    std::int64_t frames = 0;
    double seconds = 0, bytes = 0;
    std::string error;
  };
  auto measure = [&](const std::string& where, const std::string& name) {
    Figures f;
    f.store = name;
    auto store = record::OpenStore(where);
    if (!store.ok()) {
      f.error = store.error().message;
      return f;
    }
    auto id = (*store)->BeginEpisode(session::EpisodeInfoOf(**session, "bench", "deimos"));
    if (!id.ok()) {
      f.error = id.error().message;
      return f;
    }
    // As the recorder writes: a commit every 0.25 s of episode (22 frames), as fast as it goes.
    const auto start = BenchClock::now();
    std::int64_t tick = 0;
    std::vector<record::Frame> batch;
    std::vector<record::EventRecord> batch_events;
    while (Seconds(BenchClock::now() - start) < seconds) {
      batch.clear();
      batch_events.clear();
      for (int k = 0; k < 22; ++k, ++tick) {
        record::Frame fr = frames[tick % frames.size()];
        fr.tick = tick + 1;
        batch.push_back(std::move(fr));
        for (const auto& e : events[tick % frames.size()]) batch_events.push_back(e);
      }
      if (Status s = (*store)->Append(*id, batch, batch_events); !s.ok()) {
        f.error = s.error().message;
        return f;
      }
      f.frames += static_cast<std::int64_t>(batch.size());
    }
    f.seconds = Seconds(BenchClock::now() - start);
    (void)(*store)->EndEpisode(*id, 0);
    f.bytes = static_cast<double>((*store)->Bytes(*id));
    if (!record::IsDatabaseUrl(where)) {  // the file as it is on disk, with its indexes and WAL
      store->reset();
      std::error_code ec;
      f.bytes = static_cast<double>(fs::file_size(file, ec));
      if (fs::exists(fs::path(file.string() + "-wal"))) f.bytes += static_cast<double>(fs::file_size(fs::path(file.string() + "-wal"), ec));
    } else {
      (void)(*store)->Delete(*id);
    }
    return f;
  };
  std::vector<Figures> all = {measure(file.string(), "sqlite")};
  if (!pg.empty()) {
    all.push_back(measure(pg, "postgresql"));
  } else {
    Figures none;
    none.store = "postgresql";
    none.error = pg_note;
    all.push_back(none);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  int rc = 0;
  if (!args.json) {
    std::cout << std::fixed << std::setprecision(1)
              << "deimos bench record: frames of the PR2 in its kitchen (39 DOFs, 99 links derived by FK, 3 objects, 2 arms, "
                 "events), a commit per 22 frames (0.25 s of episode), " << seconds << " s per store\n"
              << "(the 2020 reference logged raw poses to JSON files and imported them into MongoDB afterwards; no figures)\n\n";
  }
  for (const Figures& f : all) {
    const double fps = f.seconds > 0 ? f.frames / f.seconds : 0;
    const double minutes = f.frames / 90.0 / 60.0;
    const double mb_per_minute = minutes > 0 ? f.bytes / 1e6 / minutes : 0;
    if (!f.error.empty()) {
      rc = 1;
      std::cerr << "deimos bench record: " << f.store << ": " << f.error << "\n";
    }
    if (args.json) {
      Json j = {{"area", "record"}, {"store", f.store}, {"frames", f.frames}, {"seconds", f.seconds}, {"frames_per_s", fps},
                {"realtime_factor", fps / 90.0}, {"mb_per_episode_minute", mb_per_minute}};
      if (!f.error.empty()) j["error"] = f.error;
      std::cout << j.dump() << "\n";
      continue;
    }
    std::cout << std::left << std::setw(12) << f.store;
    if (!f.error.empty()) {
      std::cout << "failed: " << f.error << "\n";
      continue;
    }
    std::cout << std::setprecision(0) << fps << " frames/s = " << fps / 90.0 << " x the 90 Hz a session needs;  "
              << std::setprecision(1) << mb_per_minute << " MB per minute of episode"
              << (f.store == "postgresql" ? " (the rows' bytes; indexes and page overhead come on top)" : " (the file)") << "\n";
  }
  return rc;
}

}  // namespace deimos::app
