// The KnowRob NEEM export: mongodump BSON (through libbson) of tf, SOMA/DUL triples and
// annotations, and meta.json.
#include <bson/bson.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "deimos/record/export_util.h"
#include "deimos/record/ontology.h"

namespace deimos::record {

namespace fs = std::filesystem;
using nlohmann::json;
using internal::EachFrame;
using internal::kDul;
using internal::kSoma;
using internal::Millis;
using internal::ToPose;
using internal::ToTransform;
using internal::WithAncestors;

namespace {

// --- NEEM --------------------------------------------------------------------------------------

constexpr const char* kRdfType = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
constexpr const char* kXsdDouble = "http://www.w3.org/2001/XMLSchema#double";

// A mongodump collection: `<dir>/<db>/<collection>.bson` plus its `.metadata.json`.
class BsonCollection {
 public:
  BsonCollection(const fs::path& root, const std::string& db, const std::string& name) : name_(name) {
    fs::create_directories(root / db);
    path_ = root / db / (name + ".bson");
    out_.open(path_, std::ios::binary);
    std::ofstream(root / db / (name + ".metadata.json"))
        << json{{"options", json::object()},
                {"indexes", json::array({{{"v", 2}, {"key", {{"_id", 1}}}, {"name", "_id_"}}})},
                {"collectionName", name},
                {"type", "collection"}}
               .dump()
        << "\n";
  }
  bool ok() const { return static_cast<bool>(out_); }
  const fs::path& path() const { return path_; }
  // Writes the document with an _id first, as mongodump files have.
  void Write(const bson_t* body) {
    bson_t doc;
    bson_init(&doc);
    bson_oid_t oid;
    bson_oid_init(&oid, nullptr);
    BSON_APPEND_OID(&doc, "_id", &oid);
    bson_concat(&doc, body);
    out_.write(reinterpret_cast<const char*>(bson_get_data(&doc)), doc.len);
    bson_destroy(&doc);
    ++count_;
  }
  std::int64_t count() const { return count_; }

 private:
  std::string name_;
  fs::path path_;
  std::ofstream out_;
  std::int64_t count_ = 0;
};

// The tf logger's document: header{seq, stamp, frame_id}, child_frame_id, transform, and the
// logger's own __recorded and __topic.
void WriteTf(BsonCollection& tf, std::int32_t seq, std::int64_t stamp_ms, const std::string& parent,
             const std::string& child, const Pose7& p, std::int64_t recorded_ms) {
  bson_t doc, header, transform, translation, rotation;
  bson_init(&doc);
  BSON_APPEND_DOCUMENT_BEGIN(&doc, "header", &header);
  BSON_APPEND_INT32(&header, "seq", seq);
  BSON_APPEND_DATE_TIME(&header, "stamp", stamp_ms);
  BSON_APPEND_UTF8(&header, "frame_id", parent.c_str());
  bson_append_document_end(&doc, &header);
  BSON_APPEND_UTF8(&doc, "child_frame_id", child.c_str());
  BSON_APPEND_DOCUMENT_BEGIN(&doc, "transform", &transform);
  BSON_APPEND_DOCUMENT_BEGIN(&transform, "translation", &translation);
  BSON_APPEND_DOUBLE(&translation, "x", p[0]);
  BSON_APPEND_DOUBLE(&translation, "y", p[1]);
  BSON_APPEND_DOUBLE(&translation, "z", p[2]);
  bson_append_document_end(&transform, &translation);
  BSON_APPEND_DOCUMENT_BEGIN(&transform, "rotation", &rotation);
  BSON_APPEND_DOUBLE(&rotation, "x", p[3]);
  BSON_APPEND_DOUBLE(&rotation, "y", p[4]);
  BSON_APPEND_DOUBLE(&rotation, "z", p[5]);
  BSON_APPEND_DOUBLE(&rotation, "w", p[6]);
  bson_append_document_end(&transform, &rotation);
  bson_append_document_end(&doc, &transform);
  BSON_APPEND_DATE_TIME(&doc, "__recorded", recorded_ms);
  BSON_APPEND_UTF8(&doc, "__topic", "tf");
  tf.Write(&doc);
  bson_destroy(&doc);
}

// Whether `p` moved past the thresholds from `last` (KnowRob's tf logger test).
bool Moved(const Pose7& last, const Pose7& p, double distance, double angle) {
  if (distance <= 0 && angle <= 0) return true;
  const double d = std::sqrt((p[0] - last[0]) * (p[0] - last[0]) + (p[1] - last[1]) * (p[1] - last[1]) +
                             (p[2] - last[2]) * (p[2] - last[2]));
  if (d > distance) return true;
  const double dot = std::abs(p[3] * last[3] + p[4] * last[4] + p[5] * last[5] + p[6] * last[6]);
  return 2.0 * std::acos(std::min(1.0, dot)) > angle;
}

void AppendStrings(bson_t* doc, const char* key, const std::vector<std::string>& values) {
  bson_t array;
  BSON_APPEND_ARRAY_BEGIN(doc, key, &array);
  for (size_t k = 0; k < values.size(); ++k) BSON_APPEND_UTF8(&array, std::to_string(k).c_str(), values[k].c_str());
  bson_append_array_end(doc, &array);
}

// SOMA/DUL triples in KnowRob's triples collection: {s, p, o, p*, o*, graph, scope}.
class Triples {
 public:
  explicit Triples(BsonCollection& c) : c_(c) {}
  void Add(const std::string& s, const std::string& p, const std::string& o) { Write(s, p, &o, 0); }
  void Add(const std::string& s, const std::string& p, double o) { Write(s, p, nullptr, o); }

 private:
  void Write(const std::string& s, const std::string& p, const std::string* o, double value) {
    bson_t doc, ostar, scope, time;
    bson_init(&doc);
    BSON_APPEND_UTF8(&doc, "s", s.c_str());
    BSON_APPEND_UTF8(&doc, "p", p.c_str());
    if (o) {
      BSON_APPEND_UTF8(&doc, "o", o->c_str());
    } else {
      BSON_APPEND_DOUBLE(&doc, "o", value);
      BSON_APPEND_UTF8(&doc, "unit", kXsdDouble);
    }
    AppendStrings(&doc, "p*", WithAncestors(p));
    if (o) {
      AppendStrings(&doc, "o*", p == kRdfType ? WithAncestors(*o) : std::vector<std::string>{*o});
    } else {
      BSON_APPEND_ARRAY_BEGIN(&doc, "o*", &ostar);
      BSON_APPEND_DOUBLE(&ostar, "0", value);
      bson_append_array_end(&doc, &ostar);
    }
    BSON_APPEND_UTF8(&doc, "graph", "user");
    BSON_APPEND_DOCUMENT_BEGIN(&doc, "scope", &scope);
    BSON_APPEND_DOCUMENT_BEGIN(&scope, "time", &time);
    BSON_APPEND_DOUBLE(&time, "since", 0.0);
    BSON_APPEND_DOUBLE(&time, "until", std::numeric_limits<double>::infinity());
    bson_append_document_end(&scope, &time);
    bson_append_document_end(&doc, &scope);
    c_.Write(&doc);
    bson_destroy(&doc);
  }
  BsonCollection& c_;
};

std::string Iri(const std::string& ns, const std::string& name) { return ns + name; }

// IRIs of the episode's individuals: <ns>Name_<episode>_<k>.
class Names {
 public:
  explicit Names(std::int64_t episode) : prefix_("http://www.ease-crc.org/ont/deimos/episode_" + std::to_string(episode) + "#") {}
  std::string New(const std::string& kind) { return prefix_ + kind + "_" + std::to_string(++count_[kind]); }
  std::string Named(const std::string& name) { return prefix_ + name; }

 private:
  std::string prefix_;
  std::map<std::string, int> count_;
};

}  // namespace

Result<NeemSummary> ExportNeem(EpisodeStore& store, std::int64_t episode, const fs::path& dir, const ExportOptions& options) {
  auto info = store.Get(episode);
  if (!info.ok()) return info.error();
  auto events = store.Events(episode);
  if (!events.ok()) return events.error();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Error{ErrorCode::kIo, dir.string() + ": cannot create the NEEM folder: " + ec.message()};
  NeemSummary summary;
  const double t0 = info->started;
  const std::int64_t recorded = Millis(t0);

  // tf: the root link in the world, every other link in its parent, every object in the world.
  // The frames are kept for the activity below (its phases come from the gripper and objects).
  std::vector<Frame> frames;
  {
    BsonCollection tf(dir / "tf", "roslog", "tf");
    if (!tf.ok()) return Error{ErrorCode::kIo, tf.path().string() + ": cannot write"};
    const size_t nl = options.link_poses ? info->links.size() : 0;
    if (nl && options.link_parents.size() != nl) {
      return InvalidInput("NEEM export: " + std::to_string(options.link_parents.size()) + " link parents for " +
                          std::to_string(nl) + " links");
    }
    std::vector<Pose7> last_link(nl), last_object(info->objects.size());
    std::vector<bool> logged_link(nl, false), logged_object(info->objects.size(), false);
    std::int32_t seq = 0;
    Status s = EachFrame(store, *info, options, [&](const Frame& f) -> Status {
      frames.push_back(f);
      const std::int64_t stamp = Millis(t0 + f.t);
      if (nl) {
        const std::vector<Pose7> world = options.link_poses(f);
        if (world.size() != nl) return InvalidInput("NEEM export: link poses do not match the episode's links");
        for (size_t l = 0; l < nl; ++l) {
          const int parent = options.link_parents[l];
          const Pose7 p = parent < 0 ? world[l] : ToPose(ToTransform(world[parent]).inverse() * ToTransform(world[l]));
          if (logged_link[l] && !Moved(last_link[l], p, options.tf_distance, options.tf_angle)) continue;
          WriteTf(tf, seq++, stamp, parent < 0 ? options.world_frame : info->links[parent], info->links[l], p, recorded);
          last_link[l] = p;
          logged_link[l] = true;
        }
      }
      for (size_t o = 0; o < info->objects.size() && o < f.objects.size(); ++o) {
        if (logged_object[o] && !Moved(last_object[o], f.objects[o], options.tf_distance, options.tf_angle)) continue;
        WriteTf(tf, seq++, stamp, options.world_frame, info->objects[o], f.objects[o], recorded);
        last_object[o] = f.objects[o];
        logged_object[o] = true;
      }
      return {};
    });
    if (!s.ok()) return s.error();
    summary.tf_documents = tf.count();
  }

  // The activity: the episode, its pick-and-places and their phases, as SOMA/DUL triples.
  const std::vector<PickAndPlace> picks = FindPickAndPlaces(*info, *events, frames);
  {
    BsonCollection c(dir / "triples", "roslog", "triples");
    if (!c.ok()) return Error{ErrorCode::kIo, c.path().string() + ": cannot write"};
    Triples t(c);
    Names n(episode);
    const std::string ep = n.Named("Episode");
    const std::string robot = n.Named(info->robot);
    t.Add(ep, kRdfType, Iri(kSoma, "Episode"));
    t.Add(robot, kRdfType, Iri(kDul, "PhysicalAgent"));
    auto interval = [&](const std::string& of, double begin, double end) {
      const std::string ti = n.New("TimeInterval");
      t.Add(ti, kRdfType, Iri(kDul, "TimeInterval"));
      t.Add(ti, Iri(kSoma, "hasIntervalBegin"), t0 + begin);
      t.Add(ti, Iri(kSoma, "hasIntervalEnd"), t0 + end);
      t.Add(of, Iri(kDul, "hasTimeInterval"), ti);
    };
    auto role = [&](const std::string& who, const std::string& type, const std::string& task) {
      const std::string r = n.New(type);
      t.Add(r, kRdfType, Iri(kSoma, type));
      t.Add(who, Iri(kDul, "hasRole"), r);
      t.Add(task, Iri(kDul, "isTaskOf"), r);
    };
    auto action = [&](const std::string& task_type, double begin, double end, const std::string& object) {
      const std::string a = n.New("Action");
      const std::string task = n.New(task_type);
      t.Add(a, kRdfType, Iri(kSoma, "PhysicalAction"));  // what SOMA's Manipulating tasks classify
      t.Add(task, kRdfType, Iri(kSoma, task_type));
      t.Add(a, Iri(kDul, "executesTask"), task);
      t.Add(a, Iri(kDul, "hasParticipant"), robot);
      t.Add(a, Iri(kSoma, "isPerformedBy"), robot);
      t.Add(a, Iri(kDul, "hasParticipant"), object);
      interval(a, begin, std::max(begin, end));
      role(robot, "AgentRole", task);
      role(object, "Patient", task);
      ++summary.actions;
      return std::pair{a, task};
    };
    const double end = info->complete ? info->ended - t0 : (frames.empty() ? 0 : frames.back().t);
    interval(ep, frames.empty() ? 0 : frames.front().t, std::max(end, frames.empty() ? 0 : frames.back().t));
    for (const std::string& o : info->objects) t.Add(n.Named(o), kRdfType, Iri(kDul, "PhysicalObject"));
    for (const PickAndPlace& p : picks) {
      const std::string object = n.Named(p.object);
      const double last = p.release_end >= 0 ? p.release_end : (frames.empty() ? p.grasp : frames.back().t);
      auto [whole, whole_task] = action("Transporting", p.grasp_start, last, object);
      t.Add(ep, Iri(kDul, "includesAction"), whole);
      if (!p.from.empty()) role(n.Named(p.from), "Origin", whole_task);
      if (!p.to.empty()) role(n.Named(p.to), "Destination", whole_task);
      auto part = [&](const std::string& type, double b, double e) {
        if (b < 0 || e < 0) return;
        auto [a, task] = action(type, b, e, object);
        t.Add(whole, Iri(kDul, "hasConstituent"), a);
        t.Add(ep, Iri(kDul, "includesAction"), a);
      };
      part("Grasping", p.grasp_start, p.grasp);
      part("PickingUp", p.grasp, p.lift_off);
      part("Placing", p.place_start, std::max(p.release, p.set_down));
      part("Releasing", p.release, p.release_end);
    }
    summary.triples = c.count();
  }

  // Annotations: every event as recorded, on the wall clock.
  {
    BsonCollection c(dir / "annotations", "roslog", "annotations");
    if (!c.ok()) return Error{ErrorCode::kIo, c.path().string() + ": cannot write"};
    for (const EventRecord& e : *events) {
      bson_t doc;
      bson_init(&doc);
      BSON_APPEND_DATE_TIME(&doc, "stamp", Millis(t0 + e.t));
      BSON_APPEND_DOUBLE(&doc, "t", e.t);
      BSON_APPEND_UTF8(&doc, "kind", e.kind.c_str());
      BSON_APPEND_UTF8(&doc, "subject", e.subject.c_str());
      BSON_APPEND_UTF8(&doc, "other", e.other.c_str());
      BSON_APPEND_DOUBLE(&doc, "value", e.value);
      bson_error_t error;
      if (bson_t* event = e.json.empty() ? nullptr : bson_new_from_json(reinterpret_cast<const uint8_t*>(e.json.data()),
                                                                          static_cast<ssize_t>(e.json.size()), &error)) {
        BSON_APPEND_DOCUMENT(&doc, "event", event);
        bson_destroy(event);
      }
      c.Write(&doc);
      bson_destroy(&doc);
    }
    summary.annotations = c.count();
  }

  // meta.json, as the NEEM hub describes a NEEM.
  json meta = {{"name", "deimos episode " + std::to_string(episode) + (info->task.empty() ? "" : ": " + info->task)},
               {"description", "A person in VR as the robot " + info->robot + " in " + info->world +
                                   ", recorded by Deimos (every frame; robot links by forward kinematics)."},
               {"created_by", options.software},
               {"created_at", info->started},
               {"model_version", "SOMA 1.2"},
               {"activity", {{"name", info->task.empty() ? std::string("pick and place") : info->task}}},
               {"agent", info->robot},
               {"environment", info->world},
               {"keywords", {"VR", "teleoperation", "pick and place", "deimos"}},
               {"deimos", {{"episode", episode}, {"frames", info->frames}, {"rate", info->rate},
                           {"complete", info->complete}, {"tf_documents", summary.tf_documents},
                           {"triples", summary.triples}, {"annotations", summary.annotations}}}};
  std::ofstream(dir / "meta.json") << meta.dump(2) << "\n";
  if (!fs::exists(dir / "meta.json")) return Error{ErrorCode::kIo, (dir / "meta.json").string() + ": cannot write"};
  return summary;
}

}  // namespace deimos::record
