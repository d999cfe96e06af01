// Exports of a recorded episode, read back as their users read them: the KnowRob NEEM's BSON
// through libbson (tf documents as the tf logger writes them, SOMA/DUL triples of the
// pick-and-place), and the robomimic HDF5 file through h5py.
#include <bson/bson.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "deimos/common/testing.h"
#include "deimos/session/test/kitchen.h"
#include "deimos/embody/script.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/record/export.h"
#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/session/recording.h"

namespace deimos::session {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The cup episode, recorded once for all tests here, with what MuJoCo had at every tick.
struct Recorded {
  fs::path file;
  std::unique_ptr<Session> session;
  std::map<std::int64_t, std::vector<RigidTransform>> links;  // tick -> every link in MuJoCo
};

const Recorded& CupEpisode() {
  static Recorded* r = [] {
    auto* out = new Recorded();
    out->session = testing::KitchenSession();
    out->file = deimos::testing::TempDir("export") / "episodes.db";
    auto store = record::OpenSqliteStore(out->file);
    auto recorder = record::Recorder::Start(std::move(store).value(), EpisodeInfoOf(*out->session, "cup to island", "test"));
    const model::RobotModel& robot = out->session->mapping().robot();
    testing::RecordScript(*out->session, "cup_to_island", **recorder, [&](const std::vector<record::EventRecord>&) {
      if (out->session->ticks() % 100 == 0) {
        for (int l = 0; l < robot.num_links(); ++l) out->links[out->session->ticks()].push_back(out->session->world().RobotLinkPose(l));
      }
    });
    EXPECT_TRUE((*recorder)->Finish(2e9).ok());
    return out;
  }();
  return *r;
}

record::Pose7 Pose(const RigidTransform& X) {
  const Eigen::Quaterniond q(X.linear());
  return {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()};
}

// The exporter's view of the robot: link poses by our FK.
record::ExportOptions Options(const model::RobotModel& robot, kinematics::KinematicsData& fk) {
  record::ExportOptions o;
  o.link_poses = [&](const record::Frame& f) {
    const auto& b = f.base;
    kinematics::ForwardKinematics(robot, fk, f.q, MakeTransform(Eigen::Vector3d(b[0], b[1], b[2]), b[3], b[4], b[5], b[6]));
    std::vector<record::Pose7> out;
    for (int l = 0; l < robot.num_links(); ++l) out.push_back(Pose(fk.X_WL(l)));
    return out;
  };
  for (int l = 0; l < robot.num_links(); ++l) o.link_parents.push_back(robot.link(l).parent_link);
  return o;
}

// Every document of a mongodump .bson file, as JSON (relaxed extended JSON: dates as {"$date"}).
std::vector<json> ReadBson(const fs::path& file) {
  std::vector<json> out;
  bson_error_t error;
  bson_reader_t* reader = bson_reader_new_from_file(file.c_str(), &error);
  EXPECT_NE(reader, nullptr) << file << ": " << error.message;
  if (!reader) return out;
  const bson_t* doc;
  bool eof = false;
  while ((doc = bson_reader_read(reader, &eof))) {
    size_t length = 0;
    char* text = bson_as_relaxed_extended_json(doc, &length);
    out.push_back(json::parse(text));
    bson_free(text);
  }
  EXPECT_TRUE(eof) << file << ": a document is cut off";
  bson_reader_destroy(reader);
  return out;
}

// The BSON types the tf logger writes, checked on the raw document.
void ExpectTfTypes(const fs::path& file) {
  bson_error_t error;
  bson_reader_t* reader = bson_reader_new_from_file(file.c_str(), &error);
  ASSERT_NE(reader, nullptr);
  const bson_t* doc;
  int checked = 0;
  while ((doc = bson_reader_read(reader, nullptr)) && checked < 500) {
    bson_iter_t it;
    auto type_of = [&](const char* path) {
      return bson_iter_init(&it, doc) && bson_iter_find_descendant(&it, path, &it) ? bson_iter_type(&it) : BSON_TYPE_EOD;
    };
    EXPECT_EQ(type_of("_id"), BSON_TYPE_OID);
    EXPECT_EQ(type_of("header.seq"), BSON_TYPE_INT32);
    EXPECT_EQ(type_of("header.stamp"), BSON_TYPE_DATE_TIME);
    EXPECT_EQ(type_of("header.frame_id"), BSON_TYPE_UTF8);
    EXPECT_EQ(type_of("child_frame_id"), BSON_TYPE_UTF8);
    for (const char* p : {"transform.translation.x", "transform.translation.y", "transform.translation.z", "transform.rotation.x",
                          "transform.rotation.y", "transform.rotation.z", "transform.rotation.w"}) {
      EXPECT_EQ(type_of(p), BSON_TYPE_DOUBLE) << p;
    }
    EXPECT_EQ(type_of("__recorded"), BSON_TYPE_DATE_TIME);
    EXPECT_EQ(type_of("__topic"), BSON_TYPE_UTF8);
    ++checked;
  }
  EXPECT_EQ(checked, 500);
  bson_reader_destroy(reader);
}

RigidTransform TfTransform(const json& d) {
  const json& t = d["transform"]["translation"];
  const json& r = d["transform"]["rotation"];
  return MakeTransform(Eigen::Vector3d(t["x"], t["y"], t["z"]), r["x"], r["y"], r["z"], r["w"]);
}

// Relaxed extended JSON writes dates as ISO 8601 text: "2026-12-12T12:26:20.011Z".
std::int64_t Stamp(const json& d) {
  const std::string iso = d["header"]["stamp"]["$date"];
  std::tm tm{};
  int ms = 0;
  std::sscanf(iso.c_str(), "%d-%d-%dT%d:%d:%d.%dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &ms);
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return static_cast<std::int64_t>(timegm(&tm)) * 1000 + ms;
}

TEST(NeemExportTest, TfDocumentsComposeToTheSimulatedLinkPoses) {
  const Recorded& rec = CupEpisode();
  const model::RobotModel& robot = rec.session->mapping().robot();
  auto store = record::OpenSqliteStore(rec.file);
  ASSERT_TRUE(store.ok());
  kinematics::KinematicsData fk(robot);
  record::ExportOptions options = Options(robot, fk);
  options.tf_distance = options.tf_angle = 0;  // every link, every frame
  std::int64_t last_progress = 0;
  options.progress = [&](std::int64_t done, std::int64_t total) {
    EXPECT_GE(done, last_progress);
    EXPECT_EQ(total, rec.session->ticks());
    last_progress = done;
  };
  const fs::path dir = deimos::testing::TempDir("neem_tf") / "neem";
  auto summary = record::ExportNeem(**store, 1, dir, options);
  ASSERT_TRUE(summary.ok()) << summary.error().message;
  EXPECT_EQ(last_progress, rec.session->ticks());
  for (const char* f : {"meta.json", "tf/roslog/tf.bson", "tf/roslog/tf.metadata.json", "triples/roslog/triples.bson",
                        "annotations/roslog/annotations.bson"}) {
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  }
  ExpectTfTypes(dir / "tf/roslog/tf.bson");
  const std::vector<json> tf = ReadBson(dir / "tf/roslog/tf.bson");
  ASSERT_EQ(static_cast<std::int64_t>(tf.size()), summary->tf_documents);
  EXPECT_EQ(tf.size(), static_cast<size_t>(rec.session->ticks()) * (robot.num_links() + 3)) << "every link and object, every frame";
  // At the sampled ticks, compose the chain map -> ... -> link from the documents of that stamp.
  const auto info = (*store)->Get(1).value();
  std::map<std::int64_t, std::map<std::string, const json*>> by_stamp;
  for (const json& d : tf) {
    EXPECT_EQ(d["__topic"], "tf");
    by_stamp[Stamp(d)][d["child_frame_id"]] = &d;
  }
  double worst = 0;
  int compared = 0;
  for (const auto& [tick, simulated] : rec.links) {
    const std::int64_t stamp = std::llround((info.started + tick / 90.0) * 1000.0);
    auto at = by_stamp.find(stamp);
    ASSERT_NE(at, by_stamp.end()) << "tick " << tick;
    for (int l = 0; l < robot.num_links(); l += 7) {
      RigidTransform X = RigidTransform::Identity();
      std::string frame = robot.link(l).name;
      int depth = 0;
      while (frame != "map" && depth++ < 100) {
        const json* d = at->second.at(frame);
        X = TfTransform(*d) * X;
        frame = (*d)["header"]["frame_id"];
      }
      ASSERT_EQ(frame, "map");
      worst = std::max(worst, (X.translation() - simulated[l].translation()).norm());
      worst = std::max(worst, Eigen::AngleAxisd(X.linear().transpose() * simulated[l].linear()).angle());
      ++compared;
    }
  }
  EXPECT_GT(compared, 100);
  EXPECT_LT(worst, 1e-9) << "the tf tree gives back where MuJoCo had every link";
  // KnowRob's logger thresholds (1 mm, 0.001 rad) keep what moves: far fewer documents.
  record::ExportOptions thin = Options(robot, fk);
  auto fewer = record::ExportNeem(**store, 1, deimos::testing::TempDir("neem_thin") / "neem", thin);
  ASSERT_TRUE(fewer.ok());
  EXPECT_LT(fewer->tf_documents * 5, summary->tf_documents);
  EXPECT_GT(fewer->tf_documents, robot.num_links());
}

TEST(NeemExportTest, TheActivityIsTheCupPickedUpTransportedAndPlacedInSomaAndDul) {
  const Recorded& rec = CupEpisode();
  const model::RobotModel& robot = rec.session->mapping().robot();
  auto store = record::OpenSqliteStore(rec.file);
  ASSERT_TRUE(store.ok());
  kinematics::KinematicsData fk(robot);
  const fs::path dir = deimos::testing::TempDir("neem_triples") / "neem";
  auto summary = record::ExportNeem(**store, 1, dir, Options(robot, fk));
  ASSERT_TRUE(summary.ok()) << summary.error().message;
  const std::vector<json> triples = ReadBson(dir / "triples/roslog/triples.bson");
  ASSERT_EQ(static_cast<std::int64_t>(triples.size()), summary->triples);
  const std::string dul = "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#";
  const std::string soma = "http://www.ease-crc.org/ont/SOMA.owl#";
  const std::string type = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
  std::multimap<std::pair<std::string, std::string>, json> spo;  // (s, p) -> o
  for (const json& t : triples) {
    for (const char* k : {"_id", "s", "p", "o", "p*", "o*", "graph", "scope"}) ASSERT_TRUE(t.contains(k)) << k << " in " << t;
    EXPECT_EQ(t["scope"]["time"]["since"], 0.0);
    EXPECT_EQ(t["scope"]["time"]["until"], json({{"$numberDouble", "Infinity"}}));
    spo.emplace(std::make_pair(t["s"].get<std::string>(), t["p"].get<std::string>()), t["o"]);
  }
  auto one = [&](const std::string& s, const std::string& p) {
    auto [a, b] = spo.equal_range({s, p});
    EXPECT_EQ(std::distance(a, b), 1) << s << " " << p;
    return a == b ? json() : a->second;
  };
  auto all = [&](const std::string& s, const std::string& p) {
    std::vector<json> out;
    for (auto [a, b] = spo.equal_range({s, p}); a != b; ++a) out.push_back(a->second);
    return out;
  };
  // The episode includes the actions; each executes a task of a SOMA type, has a time interval,
  // the robot and the cup as participants.
  std::string episode;
  for (const json& t : triples) {
    if (t["p"] == type && t["o"] == soma + "Episode") episode = t["s"];
  }
  ASSERT_FALSE(episode.empty());
  std::map<std::string, std::pair<double, double>> interval;  // task type -> [begin, end]
  std::string transporting;
  for (const json& a : all(episode, dul + "includesAction")) {
    const std::string task = one(a, dul + "executesTask");
    const std::string task_type = one(task, type);
    const std::string ti = one(a, dul + "hasTimeInterval");
    const double b = one(ti, soma + "hasIntervalBegin"), e = one(ti, soma + "hasIntervalEnd");
    EXPECT_LE(b, e) << task_type;
    interval[task_type.substr(soma.size())] = {b, e};
    std::set<std::string> participants;
    for (const json& p : all(a, dul + "hasParticipant")) participants.insert(p);
    EXPECT_EQ(participants.size(), 2u);
    EXPECT_TRUE(std::any_of(participants.begin(), participants.end(), [](const std::string& p) { return p.ends_with("#cup"); }));
    if (task_type == soma + "Transporting") transporting = a;
  }
  ASSERT_EQ(interval.size(), 5u) << "Transporting, Grasping, PickingUp, Placing, Releasing";
  for (const char* t : {"Transporting", "Grasping", "PickingUp", "Placing", "Releasing"}) ASSERT_TRUE(interval.count(t)) << t;
  EXPECT_EQ(all(transporting, dul + "hasConstituent").size(), 4u);
  // In order, inside the transport, on the episode's wall clock (the grasp came at 4.4 s: the
  // fingers close at their URDF speed).
  const auto info = (*store)->Get(1).value();
  EXPECT_NEAR(interval["Grasping"].second - info.started, 4.415, 0.05);
  EXPECT_LE(interval["Grasping"].first, interval["Grasping"].second);
  EXPECT_LE(interval["Grasping"].second, interval["PickingUp"].first + 1e-9);
  EXPECT_LE(interval["PickingUp"].second, interval["Placing"].first);
  EXPECT_LE(interval["Placing"].second, interval["Releasing"].second);
  EXPECT_DOUBLE_EQ(interval["Transporting"].first, interval["Grasping"].first);
  EXPECT_DOUBLE_EQ(interval["Transporting"].second, interval["Releasing"].second);
  // Roles: the robot an agent, the cup the patient, from the sink area to the island.
  std::map<std::string, std::string> role_of;  // role type -> who
  for (const json& t : triples) {
    if (t["p"] == dul + "hasRole") role_of[one(t["o"], type).get<std::string>().substr(soma.size())] = t["s"];
  }
  EXPECT_TRUE(role_of["AgentRole"].ends_with("#pr2"));
  EXPECT_TRUE(role_of["Patient"].ends_with("#cup"));
  EXPECT_TRUE(role_of["Origin"].ends_with("#sink_area"));
  EXPECT_TRUE(role_of["Destination"].ends_with("#island"));
  // Queried as KnowRob queries a restored NEEM, through `o*` and `p*`: the five tasks are
  // dul:Tasks (SOMA's Grasping a Manipulating), the five actions dul:Actions, and the robot that
  // performs an action is one of its participants.
  auto has = [](const json& array, const std::string& v) { return std::find(array.begin(), array.end(), v) != array.end(); };
  int tasks = 0, actions = 0, manipulating = 0;
  std::set<std::pair<std::string, std::string>> performed, participant;
  for (const json& t : triples) {
    if (has(t["p*"], type) && has(t["o*"], dul + "Task")) ++tasks;
    if (has(t["p*"], type) && has(t["o*"], dul + "Action")) ++actions;
    if (has(t["p*"], type) && has(t["o*"], soma + "Manipulating")) ++manipulating;
    if (!t["o"].is_string()) continue;
    const auto so = std::make_pair(t["s"].get<std::string>(), t["o"].get<std::string>());
    if (t["p"] == soma + "isPerformedBy") performed.insert(so);
    if (has(t["p*"], dul + "hasParticipant")) participant.insert(so);
  }
  EXPECT_EQ(tasks, 5);
  EXPECT_EQ(actions, 5);
  EXPECT_EQ(manipulating, 3) << "Grasping, PickingUp, Releasing";
  EXPECT_EQ(performed.size(), 5u);
  for (const auto& sp : performed) EXPECT_TRUE(participant.count(sp)) << sp.first;
  // Annotations: the events as recorded; meta.json as the NEEM hub lists NEEMs.
  const std::vector<json> annotations = ReadBson(dir / "annotations/roslog/annotations.bson");
  EXPECT_EQ(static_cast<std::int64_t>(annotations.size()), info.events);
  EXPECT_EQ(annotations[0]["kind"], "support_begin");
  const json meta = json::parse(std::ifstream(dir / "meta.json"));
  EXPECT_EQ(meta["agent"], "pr2");
  EXPECT_EQ(meta["activity"]["name"], "cup to island");
}

TEST(Hdf5ExportTest, Robomimic) {
  const Recorded& rec = CupEpisode();
  const model::RobotModel& robot = rec.session->mapping().robot();
  auto store = record::OpenSqliteStore(rec.file);
  ASSERT_TRUE(store.ok());
  // The same episode twice: demo_0 and demo_1.
  kinematics::KinematicsData fk(robot);
  record::ExportOptions options = Options(robot, fk);
  const fs::path file = deimos::testing::TempDir("hdf5") / "demos.hdf5";
  ASSERT_TRUE(record::ExportHdf5(**store, {1, 1}, file, options).ok());
  // Read as robomimic reads it: h5py (Debian's python3-h5py, for Debian's python3).
  const std::string script =
      "import h5py, json, sys\n"
      "f = h5py.File(sys.argv[1], 'r')\n"
      "d = f['data']\n"
      "out = {'total': int(d.attrs['total']), 'env': json.loads(d.attrs['env_args']), 'demos': sorted(d.keys())}\n"
      "g = d['demo_1']\n"
      "out['n'] = int(g.attrs['num_samples'])\n"
      "out['shapes'] = {k: list(g[k].shape) for k in ['actions', 'states', 'rewards', 'dones']}\n"
      "out['obs'] = {k: list(g['obs'][k].shape) for k in g['obs'].keys()}\n"
      "out['state_500'] = [float(x) for x in g['states'][500]]\n"
      "out['action_500'] = [float(x) for x in g['actions'][500]]\n"
      "out['dones'] = [float(g['dones'][0]), float(g['dones'][-1])]\n"
      "out['task'] = g.attrs['task']\n"
      "out['picks'] = json.loads(g.attrs['pick_and_places'])\n"
      "print(json.dumps(out))\n";
  const fs::path py = file.parent_path() / "read.py";
  std::ofstream(py) << script;
  const auto r = deimos::testing::RunCommand("/usr/bin/python3 " + py.string() + " " + file.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json out = json::parse(r.out);
  const std::int64_t n = rec.session->ticks();
  EXPECT_EQ(out["total"], 2 * n);
  EXPECT_EQ(out["demos"], json::array({"demo_0", "demo_1"}));
  EXPECT_EQ(out["n"], n);
  EXPECT_EQ(out["env"]["env_name"], "deimos/deimos_kitchen");
  EXPECT_EQ(out["task"], "cup to island");
  // The pick-and-place a learner starts from, beside the demo.
  ASSERT_EQ(out["picks"].size(), 1u);
  EXPECT_EQ(out["picks"][0]["object"], "cup");
  EXPECT_EQ(out["picks"][0]["from"], "sink_area");
  EXPECT_EQ(out["picks"][0]["to"], "island");
  EXPECT_EQ(out["picks"][0]["base_at_grasp"].size(), 7u);
  const int nq = robot.num_dofs();
  EXPECT_EQ(out["shapes"]["actions"], json::array({n, 8 * 2 + 3}));
  EXPECT_EQ(out["shapes"]["states"], json::array({n, 7 + nq + 7 * 3 + 1}));
  EXPECT_EQ(out["shapes"]["rewards"], json::array({n}));
  EXPECT_EQ(out["obs"]["robot0_joint_pos"], json::array({n, nq}));
  EXPECT_EQ(out["obs"]["object"], json::array({n, 21}));
  EXPECT_EQ(out["obs"]["operator_input"], json::array({n, 37}));
  EXPECT_EQ(out["dones"], json::array({0.0, 1.0}));
  // Row 500 is frame 500 of the episode: base, q, objects, drawer.
  const record::Frame f = (*store)->Frames(1, 501, 501).value().at(0);
  std::vector<double> state(f.base.begin(), f.base.end());
  state.insert(state.end(), f.q.begin(), f.q.end());
  for (const auto& p : f.objects) state.insert(state.end(), p.begin(), p.end());
  state.insert(state.end(), f.furniture_q.begin(), f.furniture_q.end());
  EXPECT_EQ(out["state_500"].get<std::vector<double>>(), state);
  EXPECT_EQ(out["action_500"][0].get<double>(), f.arms[0].target[0]);
  EXPECT_EQ(out["action_500"][7].get<double>(), f.arms[0].gripper);
  // An episode that is not there is an error, not an empty demo.
  EXPECT_FALSE(record::ExportHdf5(**store, {1, 7}, file, options).ok());
}

}  // namespace
}  // namespace deimos::session
