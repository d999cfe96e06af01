// deimos bench embody: per-frame mapping time (both arms) and how much of a table-setting
// session the grippers stay attached, for the PR2 and TIAGo dual.
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "bench_common.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::app {

namespace fs = std::filesystem;

namespace {

RigidTransform Grip(double x, double y, double z, double pitch_down = 0.0, double yaw = 0.0) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch_down, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

// The script's phases (label = trip * 10 + phase); grasp, lift and place are the ones near an object.
enum TripPhase { kWalk = 1, kGrasp, kLift, kCarry, kPlace, kRest };
constexpr int kTrips = 3;
int Label(int trip, TripPhase phase) { return 10 * trip + phase; }

struct Trip {
  int hand;
  RigidTransform pick, carry, place;  // grips, stage frame (the stage is the world here)
};

std::vector<Trip> Trips() {
  std::vector<Trip> trips;
  const int hands[kTrips] = {1, 0, 1};
  for (int trip = 0; trip < kTrips; ++trip) {
    const int h = hands[trip];
    const double side = h == 1 ? -0.25 : 0.25;
    // Every grip points away from the person, tilted down to the object: at the counter
    // (facing +x) as at the island (facing -x, the grip turned with them).
    trips.push_back({h, Grip(0.95, 0.2 * trip + side, 0.95, 0.6), Grip(0.7, 0.2 * trip + side, 1.1),
                     Grip(-0.95, 0.2 * trip - side, 0.95, 0.6, std::numbers::pi)});
  }
  return trips;
}

// Setting a breakfast table: three trips from the counter (x = 1) to the island (x = -1), each
// picking an object with one hand, carrying it, placing it; a person of 1.75 m, walking speed,
// hand tremor.
void TableSetting(embody::ScriptedOperator& op) {
  op.Wait(0.5).Calibrate(0.6, 0.6).Wait(0.3);  // arms raised forward, calibrated, lowered
  const std::vector<Trip> trips = Trips();
  for (int trip = 0; trip < kTrips; ++trip) {
    const Trip& t = trips[trip];
    const double y = 0.2 * trip;
    op.Phase(Label(trip, kWalk)).WalkTo(0.3, y, 0.0).LookAt({1.0, t.pick.translation().y(), 0.85}, 0.6);
    op.Phase(Label(trip, kGrasp)).Reach(t.hand, t.pick, 1.2).Squeeze(t.hand, 1.0, 0.4);
    op.Phase(Label(trip, kLift)).Reach(t.hand, t.carry, 0.8);
    op.Phase(Label(trip, kCarry)).WalkTo(-0.3, y, 3.14159).LookAt({-1.0, t.place.translation().y(), 0.85}, 0.6);
    op.Phase(Label(trip, kPlace)).Reach(t.hand, t.place, 1.2).Squeeze(t.hand, 0.0, 0.4);
    op.Phase(Label(trip, kRest)).Rest(t.hand, 0.8);
  }
  op.Phase(0).Wait(0.5);
}

// What a session would give the mapping as things to reach for: each object where it stands
// (the pick until it is lifted, the place once it is let go of) and, while it is carried, its
// place on the island.
void Interest(int label, const std::vector<Trip>& trips, std::vector<Eigen::Vector3d>& points) {
  points.clear();
  const int now = label / 10, phase = label % 10;
  for (int trip = 0; trip < kTrips; ++trip) {
    const bool lifted = trip < now || (trip == now && phase >= kLift);
    // Before it is lifted it stands at the pick; after, its place is where it goes (and then is).
    points.push_back(lifted ? trips[trip].place.translation() : trips[trip].pick.translation());
  }
}

bool NearAnObject(int label) {
  const int phase = label % 10;
  return label > 0 && (phase == kGrasp || phase == kLift || phase == kPlace);
}

struct Mode {
  const char* arms;
  bool scaled;
  const char* reach;
  embody::ReachModel model;
};

const embody::DetachReason kReasons[] = {embody::DetachReason::kBeyondReach, embody::DetachReason::kNearObject,
                                         embody::DetachReason::kOffTheArm, embody::DetachReason::kRefolding,
                                         embody::DetachReason::kTooFast};

// One robot under one mode over the whole session.
struct Row {
  std::string robot;
  Mode mode{};
  size_t frames = 0;
  std::vector<double> times, errors;  // µs per frame; cm from the hand per attached arm-frame
  int attached = 0, arm_frames = 0, near_attached = 0, near_frames = 0, detaches = 0;
  std::map<embody::DetachReason, int> by_reason;
};

void TraceArm(std::ostream& trace, const Row& row, const embody::BodyMapping& m, const embody::MappingState& state,
              size_t f, const embody::OperatorInput& in, int label, size_t a) {
  const embody::ArmOutput& arm = state.last().arms[a];
  const Eigen::Vector3d& p = arm.X_WC_target.translation();
  trace << row.robot << "," << row.mode.arms << "," << row.mode.reach << "," << f << "," << in.time << "," << label << ","
        << a << "," << arm.attached << "," << arm.near_object << "," << arm.position_error << ","
        << arm.orientation_error << "," << embody::ToString(arm.reason) << "," << p.x() << "," << p.y() << "," << p.z()
        << ",";
  std::vector<double> qa(m.chain(static_cast<int>(a)).num_dofs());
  m.chain(static_cast<int>(a)).FromModel(state.last().q, qa);
  for (size_t i = 0; i < qa.size(); ++i) trace << (i ? ";" : "") << qa[i];
  trace << "\n";
}

// Runs the session through the mapping, frame by frame, as a session would: with the things
// to grasp of each frame.
void Measure(const embody::BodyMapping& m, const std::vector<embody::OperatorInput>& inputs,
             const std::vector<int>& labels, const std::vector<Trip>& trips, std::ostream* trace, Row& row) {
  embody::MappingState state = m.MakeState();
  std::vector<Eigen::Vector3d> points;
  points.reserve(kTrips);
  row.frames = inputs.size();
  for (size_t f = 0; f < inputs.size(); ++f) {
    Interest(labels[f], trips, points);
    const auto t0 = BenchClock::now();
    m.Step(state, inputs[f], points);
    row.times.push_back(Seconds(BenchClock::now() - t0) * 1e6);
    const int busy_hand = labels[f] > 0 ? trips[labels[f] / 10].hand : -1;
    for (size_t a = 0; a < state.last().arms.size(); ++a) {
      const embody::ArmOutput& arm = state.last().arms[a];
      if (trace) TraceArm(*trace, row, m, state, f, inputs[f], labels[f], a);
      row.attached += arm.attached;
      ++row.arm_frames;
      if (arm.attached) row.errors.push_back(arm.position_error * 100);
      // Near an object: the arm of the hand that grasps, lifts or places.
      if (NearAnObject(labels[f]) && m.profile().arms[a].hand == busy_hand) {
        row.near_attached += arm.attached;
        ++row.near_frames;
      }
    }
    for (const auto& e : state.last().events) {
      if (e.type != embody::EventType::kDetached) continue;
      ++row.detaches;
      ++row.by_reason[e.reason];
    }
  }
}

void Print(Row& row, bool json) {
  const double pct = 100.0 * row.attached / std::max(1, row.arm_frames);
  const double near_pct = 100.0 * row.near_attached / std::max(1, row.near_frames);
  const double err50 = row.errors.empty() ? 0 : Quantile(row.errors, 0.5);
  const double err95 = row.errors.empty() ? 0 : Quantile(row.errors, 0.95);
  if (json) {
    Json j{{"area", "embody"}, {"robot", row.robot}, {"arms", row.mode.arms}, {"reach", row.mode.reach},
           {"frames", row.frames}, {"p50_us", Quantile(row.times, 0.5)}, {"p99_us", Quantile(row.times, 0.99)},
           {"max_us", Quantile(row.times, 1.0)}, {"attached_pct", pct}, {"near_object_attached_pct", near_pct},
           {"attached_error_p50_cm", err50}, {"attached_error_p95_cm", err95}, {"detaches", row.detaches}};
    for (embody::DetachReason r : kReasons) j["detaches_" + std::string(embody::ToString(r))] = row.by_reason[r];
    std::cout << j.dump() << std::endl;
    return;
  }
  std::ostringstream err, why;
  err << std::fixed << std::setprecision(1) << err50 << " / " << err95;
  for (embody::DetachReason r : kReasons) why << (r == kReasons[0] ? "" : " / ") << row.by_reason[r];
  std::cout << std::left << std::setw(12) << row.robot << std::setw(8) << row.mode.arms << std::setw(9) << row.mode.reach
            << std::right << std::setw(7) << row.frames << std::fixed << std::setprecision(1) << std::setw(9)
            << Quantile(row.times, 0.5) << std::setw(9) << Quantile(row.times, 0.99) << std::setw(10) << pct
            << std::setw(8) << near_pct << std::setw(13) << err.str() << std::setw(10) << row.detaches << "  "
            << why.str() << std::defaultfloat << std::endl;
}

void PrintHeader() {
  std::cout << "deimos bench embody: per-frame mapping (base, torso, head, both arms by IK, grippers) on a "
               "scripted table-setting session at 90 Hz\n"
               "goal: p99 <= 0.5 ms per frame; attached >= 90 % of the session, >= 99 % near an object "
               "(grasp, lift, place)\n"
               "reach: strict = detach beyond detach_* anywhere (the 2020 reference); nearest = strict near "
               "an object, elsewhere attached at the nearest pose within follow_* (however far, the hand at rest)\n"
               "err = the tool centre's distance from the hand while attached (p50 / p95, cm); detaches by "
               "reason: beyond reach / near object / off the arm / refolding / too fast\n\n"
            << std::left << std::setw(12) << "robot" << std::setw(8) << "arms" << std::setw(9) << "reach" << std::right
            << std::setw(7) << "frames" << std::setw(9) << "p50 us" << std::setw(9) << "p99 us" << std::setw(10)
            << "attached%" << std::setw(8) << "near%" << std::setw(13) << "err cm" << std::setw(10) << "detaches"
            << "  by reason" << "\n";
}

}  // namespace

int BenchEmbody(const BenchArgs& args, const fs::path& shared) {
  struct Subject {
    const char* name;
    fs::path urdf, profile;
  };
  const Subject subjects[] = {
      {"pr2", fs::path(DEIMOS_SOURCE_DIR) / "robots/pr2/pr2.urdf", fs::path(DEIMOS_SOURCE_DIR) / "profiles/pr2.json"},
      {"tiago_dual", shared / "robots/example-robot-data/robots/tiago_description/robots/tiago_dual.urdf",
       fs::path(DEIMOS_SOURCE_DIR) / "profiles/tiago_dual.json"},
  };
  const Mode modes[] = {{"1:1", false, "strict", embody::ReachModel::kStrict},
                        {"1:1", false, "nearest", embody::ReachModel::kNearestFeasible},
                        {"scaled", true, "strict", embody::ReachModel::kStrict},
                        {"scaled", true, "nearest", embody::ReachModel::kNearestFeasible}};
  if (!args.json) PrintHeader();
  // The person's session, once: every robot and mode is driven by the same frames.
  const std::vector<Trip> trips = Trips();
  embody::ScriptedOperator op;
  TableSetting(op);
  std::vector<embody::OperatorInput> inputs;
  std::vector<int> labels;
  while (!op.done()) {
    inputs.push_back(op.Next());
    labels.push_back(op.phase());
  }
  std::ofstream trace;
  if (!args.trace.empty()) {
    trace.open(args.trace);
    trace << "robot,arms,reach,frame,t,phase,arm,attached,near_object,position_error,orientation_error,reason,"
             "target_x,target_y,target_z,q\n";
  }
  int failures = 0;
  for (const Subject& s : subjects) {
    model::UrdfLoadOptions options;
    options.resolve_resources = false;
    Diagnostics d;
    auto robot = model::LoadUrdfFile(s.urdf, options, d);
    if (!robot.ok()) {
      std::cerr << d.Format();
      ++failures;
      continue;
    }
    auto profile = embody::LoadProfile(s.profile, **robot);
    if (!profile.ok()) {
      std::cerr << profile.error().message << "\n";
      ++failures;
      continue;
    }
    for (const Mode& mode : modes) {
      embody::MappingOptions mapping_options;
      mapping_options.scaled_arms = mode.scaled;
      mapping_options.reach = mode.model;
      auto mapping = embody::BodyMapping::Create(*robot, *profile, mapping_options);
      if (!mapping.ok()) {
        std::cerr << mapping.error().message << "\n";
        ++failures;
        continue;
      }
      Row row;
      row.robot = s.name;
      row.mode = mode;
      Measure(**mapping, inputs, labels, trips, trace.is_open() ? &trace : nullptr, row);
      Print(row, args.json);
    }
  }
  return failures ? 1 : 0;
}

}  // namespace deimos::app
