// Episode exports: KnowRob NEEM (mongodump BSON through libbson) and HDF5 (robomimic layout).
#include "deimos/record/export.h"

#include <bson/bson.h>
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "deimos/common/transform.h"

namespace deimos::record {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Every frame of the episode, telling `options.progress` how far it got.
Status EachFrame(EpisodeStore& store, const EpisodeInfo& info, const ExportOptions& options,
                 const std::function<Status(const Frame&)>& f) {
  return ForEachFrame(store, info.id, f, [&](std::int64_t done) {
    if (options.progress) options.progress(done, info.frames);
  });
}

RigidTransform ToTransform(const Pose7& p) {
  return MakeTransform(Eigen::Vector3d(p[0], p[1], p[2]), p[3], p[4], p[5], p[6]);
}

Pose7 ToPose(const RigidTransform& X) {
  const Eigen::Vector4d q = QuaternionXyzw(X);
  return {X.translation().x(), X.translation().y(), X.translation().z(), q[0], q[1], q[2], q[3]};
}

std::int64_t Millis(double seconds) { return static_cast<std::int64_t>(std::llround(seconds * 1000.0)); }

// --- NEEM --------------------------------------------------------------------------------------

constexpr const char* kRdfType = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type";
constexpr const char* kDul = "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#";
constexpr const char* kSoma = "http://www.ease-crc.org/ont/SOMA.owl#";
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

// The super-classes and super-properties KnowRob matches on. Its queries ask `o*` (an rdf:type
// triple's class and every class above it) and `p*` (the property and every one above it); it
// fills them when it is told a triple, but a NEEM restored from files is queried as stored.
// Direct parents, from SOMA 1.2.0 (SOMA-ACT.owl) and DUL 3.32. Of the roles only the DUL part
// is listed (SOMA's role classes between them and dul:Role are left out, not guessed).
const std::map<std::string, std::vector<std::string>>& Parents() {
  static const auto* parents = [] {
    const std::map<std::string, std::vector<std::string>> shortened = {
        // classes
        {"dul:Event", {"dul:Entity"}},
        {"dul:Action", {"dul:Event"}},
        {"soma:PhysicalAction", {"dul:Action"}},
        {"dul:Object", {"dul:Entity"}},
        {"dul:SocialObject", {"dul:Object"}},
        {"dul:Concept", {"dul:SocialObject"}},
        {"dul:EventType", {"dul:Concept"}},
        {"dul:Task", {"dul:EventType"}},
        {"soma:PhysicalTask", {"dul:Task"}},
        {"soma:Manipulating", {"soma:PhysicalTask"}},
        {"soma:Grasping", {"soma:Manipulating"}},
        {"soma:PickingUp", {"soma:Manipulating"}},
        {"soma:Releasing", {"soma:Manipulating"}},
        {"soma:Placing", {"soma:PhysicalTask"}},
        {"soma:ModifyingPhysicalObject", {"soma:PhysicalTask"}},
        {"soma:Transporting", {"soma:ModifyingPhysicalObject"}},
        {"dul:Role", {"dul:Concept"}},
        {"soma:AgentRole", {"dul:Role"}},
        {"soma:Patient", {"dul:Role"}},
        {"soma:Origin", {"dul:Role"}},
        {"soma:Destination", {"dul:Role"}},
        {"dul:Situation", {"dul:Entity"}},
        {"soma:Episode", {"dul:Situation"}},
        {"dul:Abstract", {"dul:Entity"}},
        {"dul:Region", {"dul:Abstract"}},
        {"dul:TimeInterval", {"dul:Region"}},
        {"dul:PhysicalObject", {"dul:Object"}},
        {"dul:Agent", {"dul:Object"}},
        {"dul:PhysicalAgent", {"dul:Agent", "dul:PhysicalObject"}},
        // properties
        {"dul:hasParticipant", {"dul:associatedWith"}},
        {"dul:involvesAgent", {"dul:hasParticipant"}},
        {"soma:isPerformedBy", {"dul:involvesAgent"}},
        {"dul:isClassifiedBy", {"dul:associatedWith"}},
        {"dul:executesTask", {"dul:isClassifiedBy"}},
        {"dul:hasRole", {"dul:isClassifiedBy"}},
        {"dul:isRelatedToConcept", {"dul:associatedWith"}},
        {"dul:isTaskOf", {"dul:isRelatedToConcept"}},
        {"dul:isSettingFor", {"dul:associatedWith"}},
        {"dul:includesEvent", {"dul:isSettingFor"}},
        {"dul:includesAction", {"dul:includesEvent"}},
        {"dul:hasConstituent", {"dul:associatedWith"}},
        {"dul:hasRegion", {"dul:associatedWith"}},
        {"dul:hasTimeInterval", {"dul:hasRegion"}},
    };
    auto iri = [](const std::string& q) { return (q.starts_with("dul:") ? kDul : kSoma) + q.substr(q.find(':') + 1); };
    auto* out = new std::map<std::string, std::vector<std::string>>();
    for (const auto& [child, ps] : shortened) {
      auto& list = (*out)[iri(child)];
      for (const std::string& q : ps) list.push_back(iri(q));
    }
    return out;
  }();
  return *parents;
}

// `iri` and everything above it, nearest first, each once.
std::vector<std::string> WithAncestors(const std::string& iri) {
  std::vector<std::string> out = {iri};
  for (size_t k = 0; k < out.size(); ++k) {
    auto it = Parents().find(out[k]);
    if (it == Parents().end()) continue;
    for (const std::string& p : it->second) {
      if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
    }
  }
  return out;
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

constexpr double kLiftHeight = 0.01;  // m above where it was grasped: lifted

std::vector<PickAndPlace> FindPickAndPlaces(const EpisodeInfo& info, const std::vector<EventRecord>& events,
                                            const std::vector<Frame>& frames) {
  std::vector<PickAndPlace> out;
  std::map<std::string, std::string> support;  // object -> the surface holding it now
  std::map<std::string, size_t> open;          // object -> its pick-and-place under way
  std::map<std::string, size_t> closed;        // object -> its last pick-and-place, released
  auto arm_of = [&](const std::string& gripper) {
    for (size_t a = 0; a < info.arms.size(); ++a) {
      if (info.arms[a] == gripper) return static_cast<int>(a);
    }
    return -1;
  };
  auto frame_at = [&](double t) {
    auto it = std::lower_bound(frames.begin(), frames.end(), t, [](const Frame& f, double v) { return f.t < v; });
    return static_cast<size_t>(std::min<std::ptrdiff_t>(it - frames.begin(), static_cast<std::ptrdiff_t>(frames.size()) - 1));
  };
  for (const EventRecord& e : events) {
    if (e.kind == "support_begin") {
      support[e.subject] = e.other;
      if (auto it = open.find(e.subject); it != open.end()) {
        out[it->second].set_down = e.t;
        out[it->second].to = e.other;
      } else if (auto c = closed.find(e.subject); c != closed.end() && out[c->second].set_down < 0 &&
                 e.t - out[c->second].release < 1.0) {
        out[c->second].set_down = e.t;  // let go just above the surface: it settles there
        out[c->second].to = e.other;
      }
    } else if (e.kind == "support_end") {
      if (auto it = open.find(e.subject); it != open.end() && out[it->second].lift_off < 0) {
        out[it->second].lift_off = e.t;
        if (out[it->second].from.empty()) out[it->second].from = e.other;
      }
      support.erase(e.subject);
    } else if (e.kind == "grasp_begin" && !e.subject.empty()) {
      PickAndPlace p;
      p.object = e.subject;
      p.gripper = e.other;
      p.grasp = e.t;
      const json j = json::parse(e.json, nullptr, false);
      const json held = j.is_object() && j.contains("object_in_palm") ? j["object_in_palm"] : json();
      if (held.is_array() && held.size() == 7 && std::all_of(held.begin(), held.end(), [](const json& v) { return v.is_number(); })) {
        for (size_t k = 0; k < 7; ++k) p.object_in_palm[k] = held[k].get<double>();
        p.held_pose_known = true;
      }
      p.from = support.count(e.subject) ? support[e.subject] : "";
      // The gripper started closing where its closure last stopped rising before the grasp.
      const int arm = arm_of(e.other);
      p.grasp_start = e.t;
      if (arm >= 0 && !frames.empty()) {
        size_t k = frame_at(e.t);
        while (k > 0 && frames[k - 1].arms[arm].gripper < frames[k].arms[arm].gripper - 1e-9) --k;
        p.grasp_start = frames[k].t;
      }
      open[e.subject] = out.size();
      closed.erase(e.subject);
      out.push_back(p);
    } else if (e.kind == "grasp_end" && open.count(e.subject)) {
      PickAndPlace& p = out[open[e.subject]];
      p.release = e.t;
      p.release_end = e.t;
      const int arm = arm_of(p.gripper);
      if (arm >= 0 && !frames.empty()) {
        size_t k = frame_at(e.t);
        while (k + 1 < frames.size() && frames[k + 1].arms[arm].gripper < frames[k].arms[arm].gripper - 1e-9) ++k;
        p.release_end = frames[k].t;
      }
      if (p.set_down < 0 && support.count(p.object)) {  // released where it already stood
        p.to = support[p.object];
      }
      closed[e.subject] = open[e.subject];
      open.erase(e.subject);
    }
  }
  // Placing starts where the object's last descent before the release began (1 mm of slack).
  for (PickAndPlace& p : out) {
    const auto o = std::find(info.objects.begin(), info.objects.end(), p.object) - info.objects.begin();
    if (p.release < 0 || frames.empty() || o >= static_cast<std::ptrdiff_t>(info.objects.size())) continue;
    size_t k = frame_at(p.release), top = k;
    while (k > 0 && frames[k - 1].t >= p.grasp) {
      --k;
      if (frames[k].objects[o][2] > frames[top].objects[o][2]) top = k;
      if (frames[k].objects[o][2] < frames[top].objects[o][2] - 0.001) break;
    }
    p.place_start = frames[top].t;
  }
  // Where the robot stood and where the object was: the frames at those moments.
  for (PickAndPlace& p : out) {
    const auto o = static_cast<size_t>(std::find(info.objects.begin(), info.objects.end(), p.object) - info.objects.begin());
    if (frames.empty() || o >= info.objects.size()) continue;
    const Frame& at_grasp = frames[frame_at(p.grasp)];
    p.base_at_grasp = at_grasp.base;
    if (o < at_grasp.objects.size()) p.object_at_grasp = at_grasp.objects[o];
    // Lifted: 1 cm above where it was grasped (its support ends at the grasp itself: the world
    // counts a held object as supported by nothing).
    if (p.lift_off >= 0 && o < at_grasp.objects.size()) {
      const double end = p.release >= 0 ? p.release : frames.back().t;
      for (size_t k = frame_at(p.grasp); k < frames.size() && frames[k].t <= end; ++k) {
        if (o < frames[k].objects.size() && frames[k].objects[o][2] >= p.object_at_grasp[2] + kLiftHeight) {
          p.lift_off = frames[k].t;
          break;
        }
      }
    }
    const double released = p.release >= 0 ? p.release : frames.back().t;
    p.base_at_release = frames[frame_at(released)].base;
    const Frame& resting = frames[frame_at(std::max({p.set_down, p.release_end, released}))];
    if (o < resting.objects.size()) p.object_placed = resting.objects[o];
  }
  return out;
}

Frame PickAndPlaceView(const Frame& f) {
  Frame v;
  v.tick = f.tick;
  v.t = f.t;
  v.base = f.base;
  v.objects = f.objects;
  v.arms = f.arms;
  return v;
}

Pose7 RelativePose(const Pose7& frame, const Pose7& p) { return ToPose(ToTransform(frame).inverse() * ToTransform(p)); }

Result<std::vector<PickAndPlace>> ReadPickAndPlaces(EpisodeStore& store, const EpisodeInfo& info,
                                                    const std::vector<EventRecord>& events) {
  std::vector<Frame> frames;
  Status read = ForEachFrame(store, info.id, [&](const Frame& f) {
    frames.push_back(PickAndPlaceView(f));
    return Status{};
  });
  if (!read.ok()) return read.error();
  return FindPickAndPlaces(info, events, frames);
}

json PickAndPlaceJson(const PickAndPlace& p) {
  auto pose = [](const Pose7& x) { return json::array({x[0], x[1], x[2], x[3], x[4], x[5], x[6]}); };
  json j = {{"type", "pick_and_place"}, {"object", p.object}, {"gripper", p.gripper}, {"from", p.from}, {"to", p.to},
            {"grasp_start", p.grasp_start}, {"grasp", p.grasp}, {"lift_off", p.lift_off}, {"place_start", p.place_start},
            {"set_down", p.set_down}, {"release", p.release}, {"release_end", p.release_end},
            {"base_at_grasp", pose(p.base_at_grasp)}, {"base_at_release", pose(p.base_at_release)},
            {"object_at_grasp", pose(p.object_at_grasp)}, {"object_placed", pose(p.object_placed)},
            {"object_in_base_at_grasp", pose(RelativePose(p.base_at_grasp, p.object_at_grasp))},
            {"object_in_base_at_release", pose(RelativePose(p.base_at_release, p.object_placed))}};
  j["object_in_palm"] = p.held_pose_known ? pose(p.object_in_palm) : json();
  return j;
}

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

// --- HDF5 --------------------------------------------------------------------------------------

namespace {

// Closes an HDF5 handle when it goes out of scope.
struct H5 {
  hid_t id = -1;
  herr_t (*close)(hid_t) = nullptr;
  H5(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  ~H5() {
    if (id >= 0 && close) close(id);
  }
  H5(const H5&) = delete;
  H5& operator=(const H5&) = delete;
  operator hid_t() const { return id; }
};

Status WriteMatrix(hid_t group, const std::string& name, const std::vector<double>& data, hsize_t rows, hsize_t cols,
                   const std::string& file) {
  const hsize_t dims[2] = {rows, cols};
  const int rank = cols == 0 ? 1 : 2;
  H5 space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
  H5 props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (rows > 0) {
    const hsize_t chunk[2] = {std::min<hsize_t>(rows, 1024), std::max<hsize_t>(cols, 1)};
    H5Pset_chunk(props, rank, chunk);
    H5Pset_deflate(props, 4);
  }
  H5 set(H5Dcreate2(group, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, props, H5P_DEFAULT), H5Dclose);
  if (set < 0 || (rows > 0 && H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)) {
    return Error{ErrorCode::kIo, file + ": cannot write dataset " + name};
  }
  return {};
}

void StringAttribute(hid_t where, const std::string& name, const std::string& value) {
  H5 type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  H5 space(H5Screate(H5S_SCALAR), H5Sclose);
  H5 attr(H5Acreate2(where, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const char* p = value.c_str();
  H5Awrite(attr, type, &p);
}

void IntAttribute(hid_t where, const std::string& name, std::int64_t value) {
  H5 space(H5Screate(H5S_SCALAR), H5Sclose);
  H5 attr(H5Acreate2(where, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(attr, H5T_NATIVE_INT64, &value);
}

}  // namespace

Status ExportHdf5(EpisodeStore& store, const std::vector<std::int64_t>& episodes, const fs::path& file,
                  const ExportOptions& options) {
  if (episodes.empty()) return InvalidInput("HDF5 export: no episodes given");
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors come back as Status, not printed
  H5 f(H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (f < 0) return Error{ErrorCode::kIo, file.string() + ": cannot create the HDF5 file"};
  H5 data(H5Gcreate2(f, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  std::int64_t total = 0;
  EpisodeInfo first;
  for (size_t k = 0; k < episodes.size(); ++k) {
    auto info = store.Get(episodes[k]);
    if (!info.ok()) return info.error();
    if (k == 0) first = *info;
    if (info->dofs != first.dofs || info->objects != first.objects || info->arms != first.arms) {
      return InvalidInput("HDF5 export: episode " + std::to_string(episodes[k]) +
                          " has other DOFs, objects or arms than episode " + std::to_string(first.id) +
                          " (one file holds one robot in one world)");
    }
    const size_t nq = info->dofs.size(), no = info->objects.size(), na = info->arms.size(), nf = info->furniture_dofs.size();
    const size_t state_width = 7 + nq + 7 * no + nf;
    const size_t action_width = 8 * na + 3;
    std::vector<double> actions, states, base, q, objects, furniture, eef_pos, eef_quat, gripper, attached, input, targets;
    std::int64_t n = 0;
    size_t input_width = 0;
    std::vector<Frame> slim;  // what FindPickAndPlaces looks at
    Status s = EachFrame(store, *info, options, [&](const Frame& fr) -> Status {
      ++n;
      slim.push_back(PickAndPlaceView(fr));
      // actions: per arm the hand's target (7) and the gripper closure, then the base (x, y, yaw).
      for (const ArmFrame& a : fr.arms) {
        actions.insert(actions.end(), a.target.begin(), a.target.end());
        actions.push_back(a.gripper);
        targets.insert(targets.end(), a.target.begin(), a.target.end());
        gripper.push_back(a.gripper);
        attached.push_back(a.attached ? 1 : 0);
      }
      const RigidTransform X_WB = ToTransform(fr.base);
      actions.push_back(fr.base[0]);
      actions.push_back(fr.base[1]);
      actions.push_back(std::atan2(X_WB.linear()(1, 0), X_WB.linear()(0, 0)));
      // states: what the simulation needs to be put back: base, q, objects, furniture.
      states.insert(states.end(), fr.base.begin(), fr.base.end());
      states.insert(states.end(), fr.q.begin(), fr.q.end());
      for (const Pose7& p : fr.objects) states.insert(states.end(), p.begin(), p.end());
      states.insert(states.end(), fr.furniture_q.begin(), fr.furniture_q.end());
      base.insert(base.end(), fr.base.begin(), fr.base.end());
      q.insert(q.end(), fr.q.begin(), fr.q.end());
      for (const Pose7& p : fr.objects) objects.insert(objects.end(), p.begin(), p.end());
      furniture.insert(furniture.end(), fr.furniture_q.begin(), fr.furniture_q.end());
      if (options.tool_poses) {
        const std::vector<Pose7> tools = options.tool_poses(fr);
        if (tools.size() != na) return InvalidInput("HDF5 export: tool poses do not match the episode's arms");
        for (const Pose7& p : tools) {
          eef_pos.insert(eef_pos.end(), p.begin(), p.begin() + 3);
          eef_quat.insert(eef_quat.end(), p.begin() + 3, p.end());
        }
      }
      if (input_width == 0) input_width = fr.input.size();
      if (fr.input.size() != input_width) return InvalidInput("HDF5 export: the operator input changes width");
      input.insert(input.end(), fr.input.begin(), fr.input.end());
      return {};
    });
    if (!s.ok()) return s;
    const std::string name = "demo_" + std::to_string(k);
    H5 demo(H5Gcreate2(data, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (demo < 0) return Error{ErrorCode::kIo, file.string() + ": cannot create data/" + name};
    IntAttribute(demo, "num_samples", n);
    IntAttribute(demo, "episode", info->id);
    StringAttribute(demo, "task", info->task);
    StringAttribute(demo, "robot_urdf", info->robot_urdf);
    auto events = store.Events(info->id);
    if (!events.ok()) return events.error();
    json ev = json::array(), picks = json::array();
    for (const EventRecord& e : *events) {
      ev.push_back({{"t", e.t}, {"kind", e.kind}, {"subject", e.subject}, {"other", e.other}, {"value", e.value}});
    }
    for (const PickAndPlace& p : FindPickAndPlaces(*info, *events, slim)) picks.push_back(PickAndPlaceJson(p));
    StringAttribute(demo, "events", ev.dump());
    StringAttribute(demo, "pick_and_places", picks.dump());
    const hsize_t rows = static_cast<hsize_t>(n);
    std::vector<double> rewards(static_cast<size_t>(n), 0.0), dones(static_cast<size_t>(n), 0.0);
    if (n > 0) dones.back() = 1;
    const std::string fname = file.string();
    for (Status w : {WriteMatrix(demo, "actions", actions, rows, action_width, fname),
                     WriteMatrix(demo, "states", states, rows, state_width, fname),
                     WriteMatrix(demo, "rewards", rewards, rows, 0, fname),
                     WriteMatrix(demo, "dones", dones, rows, 0, fname)}) {
      if (!w.ok()) return w;
    }
    H5 obs(H5Gcreate2(demo, "obs", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    std::vector<Status> written = {
        WriteMatrix(obs, "robot0_base_pose", base, rows, 7, fname),
        WriteMatrix(obs, "robot0_joint_pos", q, rows, nq, fname),
        WriteMatrix(obs, "robot0_gripper_closure", gripper, rows, na, fname),
        WriteMatrix(obs, "robot0_arm_attached", attached, rows, na, fname),
        WriteMatrix(obs, "robot0_hand_target", targets, rows, 7 * na, fname),
        WriteMatrix(obs, "object", objects, rows, 7 * no, fname),
        WriteMatrix(obs, "furniture_q", furniture, rows, nf, fname),
        WriteMatrix(obs, "operator_input", input, rows, input_width, fname)};
    if (options.tool_poses) {
      written.push_back(WriteMatrix(obs, "robot0_eef_pos", eef_pos, rows, 3 * na, fname));
      written.push_back(WriteMatrix(obs, "robot0_eef_quat", eef_quat, rows, 4 * na, fname));
    }
    for (const Status& w : written) {
      if (!w.ok()) return w;
    }
    total += n;
  }
  IntAttribute(data, "total", total);
  const json env = {{"env_name", "deimos/" + first.world},
                    {"type", 4},
                    {"env_kwargs",
                     {{"robot", first.robot}, {"profile", first.profile}, {"world", first.world}, {"rate", first.rate},
                      {"dofs", first.dofs}, {"objects", first.objects}, {"arms", first.arms},
                      {"furniture_dofs", first.furniture_dofs},
                      {"actions", "per arm: hand target x y z qx qy qz qw, gripper closure 0..1; then base x, y, yaw"},
                      {"states", "base pose 7, joint positions, object poses 7 each, furniture joints"}}}};
  StringAttribute(data, "env_args", env.dump());
  if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) return Error{ErrorCode::kIo, file.string() + ": cannot write"};
  return {};
}

}  // namespace deimos::record
