#include "deimos/act/executor.h"

#include <algorithm>
#include <optional>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "deimos/common/random.h"
#include "deimos/learn/learner.h"
#include "deimos/record/recorder.h"

namespace deimos::act {

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

RigidTransform FromPlanar(const learn::Planar& p) { return YawFrame(Eigen::Vector3d(p[0], p[1], 0), p[2]); }

RigidTransform Lifted(const RigidTransform& X, double dz) {
  RigidTransform Y = X;
  Y.translation().z() += dz;
  return Y;
}

}  // namespace

std::string ActEvent::ToJson() const {
  nlohmann::json j = {{"type", "act"}, {"t", time}, {"stage", stage}, {"what", what}};
  if (!object.empty()) j["object"] = object;
  if (!reason.empty()) j["reason"] = reason;
  if (tried > 0) j["tried"] = tried;
  if (what == "base_pose" || what == "base_rejected") j["base"] = {x, y, yaw};
  return j.dump();
}

const learn::ObjectSkill kNoSkill{};

struct Executor::Impl {
  enum class Stage { kStart, kFetchBase, kApproach, kClose, kLift, kDeliverBase, kDescend, kOpen, kRetreat, kRecover, kDone };

  Executor* self = nullptr;
  const session::Session* session = nullptr;
  std::shared_ptr<const model::RobotModel> robot;
  const embody::RobotProfile* profile = nullptr;
  const sim::WorldModel* world = nullptr;
  const sim::Task* task = nullptr;
  learn::SkillModel skills;
  ExecutorOptions opt;
  std::unique_ptr<sim::CollisionChecker> checker;
  std::vector<std::unique_ptr<kinematics::IkSolver>> solvers;
  std::vector<std::unique_ptr<kinematics::IkData>> ik;
  std::unique_ptr<kinematics::KinematicsData> fk;
  std::vector<double> travel_q;  // model configuration for driving: the rest posture, the torso set
  int torso_dof = -1;
  Waypoint cur;
  std::vector<Waypoint> traj;
  size_t next = 0;
  Stage stage = Stage::kStart;
  std::vector<int> order;  // world object indices
  size_t k = 0;            // into order
  int object = -1, arm = -1;
  const learn::ObjectSkill* skill = nullptr;
  const learn::GraspCandidate* grasp = nullptr;
  const sim::Placement* place = nullptr;
  double rest_height = 0;   // the object's origin above its surface when it stood there
  SplitMix64 rng{1};
  Clock::time_point object_t0;
  long ik_calls = 0;

  ObjectRun setup;  // the motions before the first object
  ObjectRun& run() { return self->runs_.empty() ? setup : self->runs_.back(); }
  const sim::WorldState& state() const { return session->world(); }
  double now() const { return state().time(); }
  int gripper() const { return arm; }  // grippers are in the profile's arm order
  const kinematics::KinematicChain& chain(int a) const { return session->mapping().chain(a); }

  void Emit(ActEvent e) {
    e.time = now();
    self->notes_.push_back(e.ToJson());
    self->events_.push_back(std::move(e));
  }
  void Fail(const std::string& stage_name, const std::string& what, const std::string& reason) {
    Emit({0, world->objects[object].name, stage_name, what, reason});
    if (run().failure.empty()) {
      run().failure_stage = stage_name;
      run().failure = what;
    }
    stage = Stage::kRecover;
  }

  // --- kinematics -----------------------------------------------------------------------------

  // IK for arm `a` with the tool centre at X_WC, the base at X_WB and the rest of the robot at q
  // (model), seeded by the arm's configuration in q. Writes the chain configuration into out.
  bool Ik(int a, const RigidTransform& X_WB, std::span<const double> q, const RigidTransform& X_WC,
          std::vector<double>& out) {
    const kinematics::KinematicChain& c = chain(a);
    kinematics::ForwardKinematics(*robot, *fk, q, X_WB);
    const RigidTransform X_RT = fk->X_WL(c.root_link()).inverse() * X_WC * profile->arms[a].X_TC.inverse();
    std::vector<double> seed(c.num_dofs());
    c.FromModel(q, seed);
    kinematics::IkOptions o;
    o.max_attempts = 12;
    o.time_budget = 1.0;
    o.position_tolerance = 5e-4;
    o.orientation_tolerance = 5e-3;
    o.rest_posture = profile->arms[a].rest;
    o.random_seed = opt.seed + static_cast<std::uint64_t>(ik_calls);
    ++ik_calls;
    ++run().ik_calls;
    const kinematics::IkResult r = solvers[a]->Solve(*ik[a], X_RT, seed, o);
    if (r.status != kinematics::IkStatus::kConverged) return false;
    out.assign(ik[a]->q().begin(), ik[a]->q().end());
    return true;
  }

  // The tool centre of arm `a` where the current command puts it (leaves fk there).
  RigidTransform ToolNow(int a) {
    kinematics::ForwardKinematics(*robot, *fk, cur.q, cur.X_WB);
    return fk->X_WL(chain(a).tip_link()) * profile->arms[a].X_TC;
  }

  std::vector<double> WithArm(std::span<const double> q, int a, const std::vector<double>& chain_q) const {
    std::vector<double> m(q.begin(), q.end());
    chain(a).ToModel(chain_q, m);
    return m;
  }

  // Waypoints along a straight line of the tool from where q puts it to X_WC_to (1 cm apart),
  // each checked against `obstacles`. False when IK fails or something collides.
  bool Line(int a, const RigidTransform& X_WB, const std::vector<double>& q, const RigidTransform& X_WC_to,
            const Obstacles& obstacles, std::vector<Waypoint>& out, std::string& why, double unchecked = 0,
            double unchecked_end = 0) {
    kinematics::ForwardKinematics(*robot, *fk, q, X_WB);
    const RigidTransform X_WC_from = fk->X_WL(chain(a).tip_link()) * profile->arms[a].X_TC;
    const double d = (X_WC_to.translation() - X_WC_from.translation()).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(d / 0.01)));
    const Eigen::Quaterniond r0(X_WC_from.linear()), r1(X_WC_to.linear());
    std::vector<double> m = q, c;
    for (int i = 1; i <= n; ++i) {
      const double s = static_cast<double>(i) / n;
      RigidTransform X = RigidTransform::Identity();
      X.linear() = r0.slerp(s, r1).toRotationMatrix();
      X.translation() = X_WC_from.translation() + s * (X_WC_to.translation() - X_WC_from.translation());
      if (!Ik(a, X_WB, m, X, c)) {
        why = "the tool cannot follow a straight line there";
        return false;
      }
      std::vector<double> before(chain(a).num_dofs());
      chain(a).FromModel(m, before);
      for (size_t j = 0; j < c.size(); ++j) {
        if (std::abs(c[j] - before[j]) > 0.35) {
          why = "the arm would flip along the line";
          return false;
        }
      }
      m = WithArm(m, a, c);
      // The first `unchecked` metres leave a contact the motion starts in (fingers on a counter).
      const sim::Collision col = (s * d < unchecked || (1 - s) * d < unchecked_end) ? sim::Collision{}
                                                   : checker->Check(X_WB, m, obstacles.held, obstacles.ignore, obstacles.margin);
      if (col.colliding) {
        why = Describe(session->sim_model(), col);
        return false;
      }
      out.push_back({X_WB, m});
    }
    return true;
  }

  // Appends the time-scaled motion through `path` (from the current command) to the trajectory.
  // The torso is slow (the PR2's moves 13 mm/s): it goes to its travel height in the
  // background of every motion, within its velocity limit, instead of holding the robot up.
  void Move(const std::vector<Waypoint>& path) {
    if (path.empty()) return;
    std::vector<Waypoint> ticks;
    Waypoint from = cur;
    std::vector<Waypoint> p = path;
    if (torso_dof >= 0) {
      for (Waypoint& w : p) w.q[torso_dof] = cur.q[torso_dof];
    }
    TimeScale(*robot, from, p, 1.0 / session->rate(), opt.base, ticks);
    for (Waypoint& w : ticks) {
      AdvanceTorso(w);
      traj.push_back(std::move(w));
    }
    cur = p.back();
    if (!traj.empty() && torso_dof >= 0) cur.q[torso_dof] = traj.back().q[torso_dof];
  }
  void AdvanceTorso(Waypoint& w) {
    if (torso_dof < 0) return;
    const double step = 0.9 * torso_speed / session->rate();
    const double target = travel_q[torso_dof];
    torso_now += std::clamp(target - torso_now, -step, step);
    w.q[torso_dof] = torso_now;
  }
  // Waits until the torso is at its travel height.
  void AwaitTorso() {
    if (torso_dof < 0) return;
    while (std::abs(torso_now - travel_q[torso_dof]) > 1e-9) {
      Waypoint w = cur;
      AdvanceTorso(w);
      traj.push_back(w);
      cur = w;
    }
  }
  void Wait(double seconds) {
    const int n = static_cast<int>(std::ceil(seconds * session->rate()));
    for (int i = 0; i < n; ++i) {
      AdvanceTorso(cur);
      traj.push_back(cur);
    }
  }
  double torso_now = 0, torso_speed = 0.1;
  double fetch_torso = 0, deliver_torso = 0;  // the torso's targets at the source and at the target (StageTorsos)
  void SetGripper(double closure) {
    const embody::GripperProfile& g = profile->arms[arm].gripper;
    Waypoint w = cur;
    for (size_t i = 0; i < g.dofs.size(); ++i) w.q[g.dofs[i]] = g.open[i] + closure * (g.closed[i] - g.open[i]);
    Move({w});
    Wait(opt.settle);
  }

  bool PlanArmTo(int a, const std::vector<double>& goal_chain, const Obstacles& obstacles, std::string& why) {
    ArmPlanOptions o = opt.arm_plan;
    o.seed = opt.seed * 1000 + self->events_.size();
    auto plan = PlanArm(*checker, chain(a), cur.X_WB, cur.q, goal_chain, obstacles, o);
    if (!plan.ok()) {
      why = plan.error().message;
      return false;
    }
    run().plan_seconds.push_back(plan->seconds);
    std::vector<Waypoint> path;
    for (size_t i = 1; i < plan->path.size(); ++i) path.push_back({cur.X_WB, WithArm(cur.q, a, plan->path[i])});
    Move(path);
    return true;
  }

  // --- base poses -------------------------------------------------------------------------------

  // Candidate base poses (world) around frame X_WF: the skill's, most typical first, then its fit's
  // samples; or, heuristically, poses facing the frame's edge, clear of it.
  std::vector<RigidTransform> Candidates(const RigidTransform& X_WF, const learn::PlanarGaussian& fit,
                                         std::vector<learn::Planar> known) {
    std::vector<RigidTransform> out;
    const int max = opt.base_poses == BasePoses::kHeuristic ? opt.max_heuristic_candidates : opt.max_base_candidates;
    if (opt.base_poses == BasePoses::kHeuristic) {
      // What one writes by hand from the robot's shape: stand facing the surface's edge, just
      // clear of it, the object in front; samples around that, the nearest to it first.
      double front = 0.3;  // the base's front from its frame (the footprint's), or a guess
      if (!profile->footprint.empty()) {
        front = 0;
        for (const auto& xy : profile->footprint) front = std::max(front, xy[0]);
      }
      std::vector<std::pair<double, RigidTransform>> scored;
      for (int i = 0; i < max; ++i) {
        const double back = front + rng.Uniform(0.0, 0.35), y = rng.Uniform(-0.4, 0.4), yaw = rng.Uniform(-0.5, 0.5);
        const double gap = back - front - 0.05;
        scored.push_back({gap * gap / 0.01 + y * y / 0.0225 + yaw * yaw / 0.09, X_WF * YawFrame(Eigen::Vector3d(-back, y, 0), yaw)});
      }
      std::stable_sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      for (const auto& [score, X_WB] : scored) out.push_back(X_WB);
      return out;
    }
    std::sort(known.begin(), known.end(),
              [&](const learn::Planar& a, const learn::Planar& b) { return fit.Distance2(a) < fit.Distance2(b); });
    for (const learn::Planar& p : known) {
      if (static_cast<int>(out.size()) >= max) break;
      if (std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])) out.push_back(X_WF * FromPlanar(p));
    }
    // Samples of the fitted Gaussian (Cholesky of the covariance, a floor on each spread).
    Eigen::Matrix3d C;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) C(i, j) = fit.covariance[i][j];
    C += Eigen::Vector3d(0.02 * 0.02, 0.02 * 0.02, 0.05 * 0.05).asDiagonal();
    Eigen::LLT<Eigen::Matrix3d> llt(C);
    // A covariance from a skill file that is not one (not positive definite, not finite): the floor alone.
    const Eigen::Matrix3d L = llt.info() == Eigen::Success && llt.matrixL().toDenseMatrix().allFinite()
                                  ? Eigen::Matrix3d(llt.matrixL())
                                  : Eigen::Matrix3d(Eigen::Vector3d(0.02, 0.02, 0.05).asDiagonal());
    while (static_cast<int>(out.size()) < max) {
      Eigen::Vector3d z;
      for (int i = 0; i < 3; ++i) {  // Box-Muller
        const double u1 = std::max(1e-12, rng.Uniform(0, 1)), u2 = rng.Uniform(0, 1);
        z[i] = std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
      }
      // Wider as the tries go on: the people may all have stood where this object is not.
      const double widen = 1.0 + 0.1 * (out.size() - std::min(out.size(), known.size()));
      Eigen::Vector3d p = Eigen::Vector3d(fit.mean[0], fit.mean[1], fit.mean[2]) + widen * (L * z);
      if (!p.allFinite()) p = widen * (L * z);  // a mean that is not a number: around the frame
      out.push_back(X_WF * YawFrame(Eigen::Vector3d(p.x(), p.y(), 0), p.z()));
    }
    return out;
  }

  // --- stages -----------------------------------------------------------------------------------

  RigidTransform GraspFrame() const {
    const RigidTransform X_WO = state().ObjectPose(object);
    const double yaw = skill->lying ? YawOf(X_WO) : YawOf(task->from.X_WF);
    return YawFrame(X_WO.translation(), yaw);
  }

  void StartObject() {
    if (k >= order.size()) {
      Emit({0, "", "task", "done", ""});
      stage = Stage::kDone;
      return;
    }
    object = order[k];
    if (torso_dof >= 0) travel_q[torso_dof] = fetch_torso;  // reached during the drive, awaited before the approach
    const std::string& name = world->objects[object].name;
    skill = skills.Find(name);
    place = task->PlaceOf(name);
    self->runs_.push_back({});
    run().object = name;
    run().sim_start = now();
    object_t0 = Clock::now();
    stage = Stage::kFetchBase;
    if (!skill || skill->grasps.empty() || skill->places.empty()) {
      arm = -1;
      Fail("fetch", "no_skill", "the skill model has nothing for the " + name + " (no episode that moved it was kept)");
    }
  }

  void FetchBase() {
    checker->Update(state());
    const RigidTransform X_WO_ = GraspFrame();
    rest_height = state().ObjectPose(object).translation().z() - task->from.X_WF.translation().z();
    std::vector<learn::Planar> known;
    for (const learn::GraspCandidate& g : skill->grasps) known.push_back(g.base);
    const std::vector<RigidTransform> cands =
        Candidates(learn::EdgeFrame(task->from, X_WO_.translation()), skill->grasp_base, known);
    int tried = 0;
    for (size_t c = 0; c < cands.size(); ++c) {
      ++tried;
      ++run().fetch_candidates;
      RigidTransform X_WB = cands[c];
      X_WB.translation().z() = cur.X_WB.translation().z();
      // The grasp to reach: the candidate's own (skill order), or the most typical one.
      const learn::GraspCandidate& g =
          (opt.base_poses == BasePoses::kSkills && c < skill->grasps.size()) ? *NthTypical(c) : *NthTypical(0);
      std::string why;
      const int a = ArmIndex(g.arm, X_WB, X_WO_);
      std::vector<double> q = travel_q;
      const sim::Collision col = checker->Check(X_WB, q, {}, {}, opt.base_margin);
      if (col.colliding) why = Describe(session->sim_model(), col);
      std::vector<double> cg, cp, cl;
      const RigidTransform X_WC = X_WO_ * g.X_OC;
      const RigidTransform X_WC_pre = Pregrasp(X_WC, X_WO_, g);
      const RigidTransform X_WC_lift = Lifted(X_WC, g.lift);
      if (why.empty() && !(Ik(a, X_WB, q, X_WC_pre, cp) && Ik(a, X_WB, WithArm(q, a, cp), X_WC, cg) &&
                           Ik(a, X_WB, WithArm(q, a, cg), X_WC_lift, cl))) {
        why = "arm pose unreachable";
      }
      if (why.empty()) {
        const std::vector<int> ignore{object};
        const sim::Collision cc = checker->Check(X_WB, WithArm(q, a, cg), {}, ignore, 0.0);
        if (cc.colliding) why = "at the grasp " + Describe(session->sim_model(), cc);
      }
      Result<BasePlan> path = InvalidInput("");
      if (why.empty()) {
        Obstacles o;
        o.margin = opt.base_margin;
        path = PlanBase(*checker, cur.X_WB, X_WB, cur.q, o, opt.base_plan);
        if (!path.ok()) why = "no base path: " + path.error().message;
      }
      const double yaw = YawOf(X_WB);
      if (!why.empty()) {
        Emit({0, run().object, "fetch", "base_rejected", why, tried, X_WB.translation().x(), X_WB.translation().y(), yaw});
        continue;
      }
      Emit({0, run().object, "fetch", "base_pose", "", tried, X_WB.translation().x(), X_WB.translation().y(), yaw});
      arm = a;
      grasp = &g;
      std::vector<Waypoint> drive;
      for (size_t i = 1; i < path->path.size(); ++i) drive.push_back({path->path[i], travel_q});
      Move(drive);
      stage = Stage::kApproach;
      return;
    }
    Fail("fetch", "no_base_pose", "no base pose found (" + std::to_string(tried) + " candidates tried)");
  }

  // The n-th most typical grasp of the skill (its base nearest the fit's mean).
  const learn::GraspCandidate* NthTypical(size_t n) {
    std::vector<const learn::GraspCandidate*> v;
    for (const learn::GraspCandidate& g : skill->grasps) v.push_back(&g);
    std::stable_sort(v.begin(), v.end(), [&](auto* a, auto* b) {
      return skill->grasp_base.Distance2(a->base) < skill->grasp_base.Distance2(b->base);
    });
    return v[std::min(n, v.size() - 1)];
  }

  // The arm a candidate uses: the skill's; for heuristic poses, the arm on the object's side.
  int ArmIndex(const std::string& name, const RigidTransform& X_WB, const RigidTransform& X_WO) const {
    if (opt.base_poses == BasePoses::kHeuristic) {
      const double side = (X_WB.inverse() * X_WO.translation()).y();
      const std::string want = side < 0 ? "right" : "left";
      for (size_t a = 0; a < profile->arms.size(); ++a) {
        if (profile->arms[a].name == want) return static_cast<int>(a);
      }
    }
    for (size_t a = 0; a < profile->arms.size(); ++a) {
      if (profile->arms[a].name == name) return static_cast<int>(a);
    }
    return 0;
  }

  RigidTransform Pregrasp(const RigidTransform& X_WC, const RigidTransform& X_WO, const learn::GraspCandidate& g) const {
    RigidTransform X = X_WC;
    X.translation() -= opt.pregrasp * (X_WO.linear() * g.approach);
    return X;
  }

  void Approach() {
    if (torso_dof >= 0 && std::abs(torso_now - travel_q[torso_dof]) > 1e-9) {
      AwaitTorso();  // the grasp was checked at the travel height
      return;
    }
    checker->Update(state());
    const RigidTransform X_WO_ = GraspFrame();  // where the object really is now
    const RigidTransform X_WC = X_WO_ * grasp->X_OC;
    std::vector<double> cp;
    std::string why;
    if (!Ik(arm, cur.X_WB, cur.q, Pregrasp(X_WC, X_WO_, *grasp), cp)) {
      Fail("fetch", "arm_unreachable", "the pre-grasp is out of reach");
      return;
    }
    Obstacles free;
    free.margin = 0.01;
    if (!PlanArmTo(arm, cp, free, why)) {
      Fail("fetch", "planning_failed", why);
      return;
    }
    Obstacles touch;
    touch.margin = 0.0;
    touch.ignore = {object};
    std::vector<Waypoint> line;
    if (!Line(arm, cur.X_WB, cur.q, X_WC, touch, line, why)) {
      Fail("fetch", "arm_unreachable", "approach: " + why);
      return;
    }
    Move(line);
    SetGripper(1.0);
    stage = Stage::kClose;
  }

  void Close() {
    if (state().held_object(gripper()) != object) {
      Fail("fetch", "grasp_missed", "the gripper closed without holding the " + run().object);
      return;
    }
    Emit({0, run().object, "fetch", "grasped", ""});
    std::vector<Waypoint> line;
    std::string why;
    Obstacles o;
    o.margin = 0.0;
    o.ignore = {object};
    const RigidTransform X_WC = ToolNow(arm);
    // As high as the demonstrations lifted it, and higher where the target surface is: carried
    // at the source's height, the object (and the hand) would drive into a higher target's edge.
    const double rise = task->to.X_WF.translation().z() - task->from.X_WF.translation().z() + opt.carry_clearance;
    bool lifted = false;
    for (double lift : {std::max(grasp->lift, rise), grasp->lift}) {
      line.clear();
      lifted = Line(arm, cur.X_WB, cur.q, Lifted(X_WC, lift), o, line, why, 0.03);
      if (lifted || lift == grasp->lift) break;
    }
    if (!lifted) {
      Fail("fetch", "arm_unreachable", "lift: " + why);
      return;
    }
    Move(line);
    Wait(0.2);
    stage = Stage::kLift;
  }

  sim::HeldObject Held() const {
    return {gripper(), object, state().HeldPose(gripper())};
  }

  void Lift() {
    if (state().held_object(gripper()) != object) {
      Fail("fetch", "dropped", "the " + run().object + " slipped out while lifting");
      return;
    }
    run().fetched = true;
    stage = Stage::kDeliverBase;
  }

  // Where the tool must be for the held object to stand at X_WO_goal's position, the arm turned
  // with the base by `turn` from how it held the object at the grasp.
  RigidTransform PlaceTool(const Eigen::Vector3d& p_WO, double turn) {
    const RigidTransform X_WC = ToolNow(arm);
    const RigidTransform X_WP = fk->X_WL(session->sim_model().palm_link(gripper()));
    const RigidTransform X_CO = X_WC.inverse() * X_WP * state().HeldPose(gripper());
    RigidTransform X = RigidTransform::Identity();
    X.linear() = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix() * X_WC.linear();
    X.translation() = p_WO - X.linear() * X_CO.translation();
    return X;
  }

  Eigen::Vector3d PlaceTarget() const {
    Eigen::Vector3d p = task->X_WO(*place).translation();
    p.z() = task->to.X_WF.translation().z() + rest_height + opt.place_clearance;
    return p;
  }

  void DeliverBase() {
    // A torso that rises for a higher target rises before the drive (the object goes up, away
    // from the source), so that the robot arrives as it was checked; one that comes down does so
    // at the target (Descend), where the object is above the surface.
    if (torso_dof >= 0 && deliver_torso > torso_now + 1e-9) {
      travel_q[torso_dof] = deliver_torso;
      AwaitTorso();
      return;
    }
    checker->Update(state());
    const Eigen::Vector3d p = PlaceTarget();
    const RigidTransform X_WE = learn::EdgeFrame(task->to, p);
    std::vector<learn::Planar> known;
    for (const learn::PlaceCandidate& c : skill->places) {
      if (c.arm == profile->arms[arm].name || opt.base_poses == BasePoses::kHeuristic) known.push_back(c.base);
    }
    if (known.empty()) {
      for (const learn::PlaceCandidate& c : skill->places) known.push_back(c.base);
    }
    const std::vector<RigidTransform> cands = Candidates(X_WE, skill->place_base, known);
    const sim::HeldObject held = Held();
    int tried = 0;
    for (const RigidTransform& cand : cands) {
      ++tried;
      ++run().deliver_candidates;
      RigidTransform X_WB = cand;
      X_WB.translation().z() = cur.X_WB.translation().z();
      std::string why;
      const sim::Collision col = checker->Check(X_WB, cur.q, held, {}, opt.base_margin);
      if (col.colliding) why = Describe(session->sim_model(), col);
      const double turn = std::remainder(YawOf(X_WB) - YawOf(cur.X_WB), 2 * M_PI);
      std::vector<double> cp, cl;
      if (why.empty()) {
        // IK from the base's new pose, the torso where it will be there: the tool turned with the base.
        std::vector<double> q_at = cur.q;
        if (torso_dof >= 0) q_at[torso_dof] = deliver_torso;
        const RigidTransform X_WC = PlaceTool(p, turn);
        if (!(Ik(arm, X_WB, q_at, Lifted(X_WC, opt.place_above), cp) && Ik(arm, X_WB, WithArm(q_at, arm, cp), X_WC, cl))) {
          why = "arm pose unreachable";
        }
      }
      Result<BasePlan> path = InvalidInput("");
      if (why.empty()) {
        Obstacles o;
        o.held = held;
        o.margin = opt.base_margin;
        path = PlanBase(*checker, cur.X_WB, X_WB, cur.q, o, opt.base_plan);
        if (!path.ok()) why = "no base path: " + path.error().message;
      }
      if (!why.empty()) {
        Emit({0, run().object, "deliver", "base_rejected", why, tried, X_WB.translation().x(), X_WB.translation().y(),
              YawOf(X_WB)});
        continue;
      }
      Emit({0, run().object, "deliver", "base_pose", "", tried, X_WB.translation().x(), X_WB.translation().y(), YawOf(X_WB)});
      std::vector<Waypoint> drive;
      for (size_t i = 1; i < path->path.size(); ++i) drive.push_back({path->path[i], cur.q});
      Move(drive);
      stage = Stage::kDescend;
      return;
    }
    Fail("deliver", "no_base_pose", "no base pose found (" + std::to_string(tried) + " candidates tried)");
  }

  void Descend() {
    if (state().held_object(gripper()) != object) {
      Fail("deliver", "dropped", "the " + run().object + " fell while carrying");
      return;
    }
    if (torso_dof >= 0 && std::abs(torso_now - deliver_torso) > 1e-9) {
      travel_q[torso_dof] = deliver_torso;
      AwaitTorso();  // the place was checked at the target's torso height
      return;
    }
    checker->Update(state());
    // The tool now turns with the base: recompute from the new base (no further turn).
    const Eigen::Vector3d p = PlaceTarget();
    const RigidTransform X_WC = PlaceTool(p, 0.0);
    std::vector<double> cp;
    std::string why;
    if (!Ik(arm, cur.X_WB, cur.q, Lifted(X_WC, opt.place_above), cp)) {
      Fail("deliver", "arm_unreachable", "the pre-place is out of reach");
      return;
    }
    Obstacles o;
    o.held = Held();
    o.margin = 0.01;
    if (!PlanArmTo(arm, cp, o, why)) {
      Fail("deliver", "planning_failed", why);
      return;
    }
    o.margin = 0.0;
    std::vector<Waypoint> line;
    // The last 2 cm may touch the target surface (the fingers of a gripper holding a flat
    // object reach below it).
    if (!Line(arm, cur.X_WB, cur.q, X_WC, o, line, why, 0.0, 0.02)) {
      Fail("deliver", "arm_unreachable", "placing: " + why);
      return;
    }
    Move(line);
    SetGripper(0.0);
    stage = Stage::kOpen;
  }

  void Open() {
    if (state().held_object(gripper()) == object) {
      Fail("deliver", "planning_failed", "the gripper opened but still holds the " + run().object);
      return;
    }
    Emit({0, run().object, "deliver", "released", ""});
    run().released = true;
    std::vector<Waypoint> line;
    std::string why;
    Obstacles o;
    o.margin = 0.0;
    o.ignore = {object};
    const RigidTransform X_WC = ToolNow(arm);
    if (Line(arm, cur.X_WB, cur.q, Lifted(X_WC, opt.retreat), o, line, why, 0.03)) Move(line);
    stage = Stage::kRetreat;
  }

  // Back to the travel posture (after a delivery or a failure), then the next object.
  void Retreat() {
    checker->Update(state());
    if (run().released) {
      const auto [link, on_object] = state().support(object);
      const int target = world->furniture->FindLink(task->to.link).value_or(-1);
      const Eigen::Vector3d p = state().ObjectPose(object).translation(), goal = PlaceTarget();
      const double off = (p.head<2>() - goal.head<2>()).norm();
      if (link == target && off < 0.05) {
        Emit({0, run().object, "deliver", "placed", ""});
      } else {
        Fail("deliver", "placed_out_of_place",
             "the " + run().object + " came to rest " + std::to_string(off) + " m from its place" +
                 (link == target ? "" : ", not on the target surface"));
      }
    }
    ToTravel();
  }

  // When the robot as it stands touches the furniture (within `margin`), the base backs
  // straight out, 5 cm at a time, until it does not (the arms slide out level).
  void BackOut(double margin, std::span<const int> ignore) {
    const double yaw = YawOf(cur.X_WB);
    for (double d = 0.05; d <= 1.0 && checker->Check(cur.X_WB, cur.q, {}, ignore, margin).colliding; d += 0.05) {
      Waypoint w = cur;
      w.X_WB.translation() -= 0.05 * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
      Move({w});
    }
  }

  void ToTravel() {
    checker->Update(state());
    std::vector<int> ignore;
    if (object >= 0) ignore.push_back(object);
    BackOut(0.005, ignore);
    // Where the travel posture itself touches the furniture here (the arm that did nothing over
    // a higher surface), the base backs out, the arms as they are, until it does not.
    {
      std::vector<double> goal = cur.q;
      for (size_t a = 0; a < profile->arms.size(); ++a) {
        for (const kinematics::ChainDof& dof : chain(static_cast<int>(a)).dofs()) goal[dof.model_dof] = travel_q[dof.model_dof];
      }
      const double yaw = YawOf(cur.X_WB);
      for (double d = 0.05; d <= 0.6 && checker->Check(cur.X_WB, goal, {}, ignore, 0.005).colliding; d += 0.05) {
        Waypoint w = cur;
        w.X_WB.translation() -= 0.05 * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
        if (checker->Check(w.X_WB, cur.q, {}, ignore, 0.0).colliding) break;
        Move({w});
      }
    }
    for (size_t a = 0; a < profile->arms.size(); ++a) {
      std::vector<double> goal(chain(a).num_dofs()), now_q(chain(a).num_dofs());
      chain(a).FromModel(travel_q, goal);
      chain(a).FromModel(cur.q, now_q);
      bool same = true;
      for (size_t j = 0; j < goal.size(); ++j) same = same && std::abs(goal[j] - now_q[j]) < 1e-6;
      if (same) continue;
      Obstacles o;
      o.margin = 0.005;
      if (object >= 0) o.ignore = {object};
      std::string why;
      if (!PlanArmTo(static_cast<int>(a), goal, o, why)) {
        // Up a little first (out of whatever the arm is in), then again.
        std::vector<Waypoint> line;
        const RigidTransform X_WC = ToolNow(static_cast<int>(a));
        std::string why2;
        if (Line(static_cast<int>(a), cur.X_WB, cur.q, Lifted(X_WC, 0.08), o, line, why2)) Move(line);
        if (!PlanArmTo(static_cast<int>(a), goal, o, why)) {
          Emit({0, object >= 0 ? world->objects[object].name : "", "task", "planning_failed",
                "cannot bring the arms back to travel: " + why});
          stage = Stage::kDone;
          return;
        }
      }
    }
    // Gripper and torso as travel wants them.
    Waypoint w = cur;
    w.q = travel_q;
    Move({w});
    if (!self->runs_.empty()) {
      run().sim_end = now() + traj.size() / session->rate();
      run().wall_seconds = Since(object_t0);
    }
    ++k;
    stage = Stage::kStart;
  }

  void TravelPosture() {
    skill = nullptr;
    for (int o : order) {
      const learn::ObjectSkill* s = skills.Find(world->objects[o].name);
      if (s && !s->grasps.empty() && !skill) skill = s;
    }
    if (!skill) return;  // nothing learned: the rest posture
    const learn::GraspCandidate& g = *NthTypical(0);
    const Eigen::Matrix3d R_BC = Eigen::AngleAxisd(-g.base[2], Eigen::Vector3d::UnitZ()).toRotationMatrix() * g.X_OC.linear();
    const RigidTransform X_WB = RigidTransform::Identity();
    kinematics::ForwardKinematics(*robot, *fk, travel_q, X_WB);
    for (size_t a = 0; a < profile->arms.size(); ++a) {
      const kinematics::KinematicChain& c = chain(static_cast<int>(a));
      const int shoulder = robot->joint(c.model_joints().front()).child_link;
      const Eigen::Vector3d p_shoulder = fk->X_WL(shoulder).translation();
      RigidTransform X_WC = RigidTransform::Identity();
      X_WC.linear() = R_BC;
      // Above the higher of the two surfaces the robot works at, so that standing at either the
      // arm it does not use clears it (the source's height alone put the arms into a higher target).
      const double top = std::max(task->from.X_WF.translation().z(), task->to.X_WF.translation().z());
      bool found = false;
      for (double ahead : {0.30, 0.20, 0.40}) {
        for (double above : {0.22, 0.30, 0.15, 0.10}) {
          X_WC.translation() = Eigen::Vector3d(p_shoulder.x() + ahead, p_shoulder.y(), top + above);
          std::vector<double> q;
          if (!found && Ik(static_cast<int>(a), X_WB, travel_q, X_WC, q)) {
            travel_q = WithArm(travel_q, static_cast<int>(a), q);
            found = true;
          }
        }
      }
    }
    skill = nullptr;
  }

  // The torso at the source and at the target: what the demonstrations held there (the median
  // of the grasps' and of the places'), raised or lowered by how much higher this trial's surface
  // is than theirs, for a torso that slides along the vertical, within its limits. A skill file
  // that does not say its surfaces' heights gives the grasps' median for both. False: no grasp
  // to take it from.
  bool StageTorsos() {
    std::vector<double> grasp_torso, place_torso, from, to;
    for (const learn::ObjectSkill& s : skills.objects) {
      for (const learn::GraspCandidate& g : s.grasps) {
        grasp_torso.push_back(g.torso);
        if (std::isfinite(g.surface)) from.push_back(g.surface);
      }
      for (const learn::PlaceCandidate& p : s.places) {
        place_torso.push_back(p.torso);
        if (std::isfinite(p.surface)) to.push_back(p.surface);
      }
    }
    if (grasp_torso.empty()) return false;
    auto median = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    const model::Dof& d = robot->dofs()[torso_dof];
    const model::Joint& j = robot->joint(d.joint);
    double vertical = 0;  // how much of the torso's travel is up, in the base's frame
    if (j.type == model::JointType::kPrismatic) {
      kinematics::ForwardKinematics(*robot, *fk, travel_q, RigidTransform::Identity());
      vertical = ((fk->X_WL(j.parent_link) * j.X_PJ).linear() * j.axis).z();
    }
    auto follow = [&](double torso, double height_change) {
      return std::clamp(torso + (std::abs(vertical) > 0.5 ? height_change / vertical : 0.0), d.lower, d.upper);
    };
    fetch_torso = follow(median(grasp_torso), from.empty() ? 0.0 : task->from.X_WF.translation().z() - median(from));
    deliver_torso = to.empty() || place_torso.empty() ? fetch_torso
                                                      : follow(median(place_torso), task->to.X_WF.translation().z() - median(to));
    return true;
  }

  void Recover() {
    if (arm >= 0 && state().held_object(gripper()) >= 0) {
      SetGripper(0.0);
      return;  // opened; then back to travel
    }
    ToTravel();
  }

  // Plans the next stage; returns when there is something to play or the task is done.
  void Plan() {
    for (int guard = 0; guard < 64 && next >= traj.size() && stage != Stage::kDone; ++guard) {
      traj.clear();
      next = 0;
      switch (stage) {
        case Stage::kStart: StartObject(); break;
        case Stage::kFetchBase: FetchBase(); break;
        case Stage::kApproach: Approach(); break;
        case Stage::kClose: Close(); break;
        case Stage::kLift: Lift(); break;
        case Stage::kDeliverBase: DeliverBase(); break;
        case Stage::kDescend: Descend(); break;
        case Stage::kOpen: Open(); break;
        case Stage::kRetreat: Retreat(); break;
        case Stage::kRecover: {
          const bool holding = arm >= 0 && state().held_object(gripper()) >= 0;
          Recover();
          if (holding) stage = Stage::kRecover;  // after opening, the travel posture
          break;
        }
        case Stage::kDone: break;
      }
    }
  }
};

Executor::Executor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) { impl_->self = this; }
Executor::~Executor() = default;

long Executor::collision_checks() const { return impl_->checker->checks(); }

void Executor::TakeNotes(std::vector<std::string>& out) {
  for (std::string& n : notes_) out.push_back(std::move(n));
  notes_.clear();
}


Result<std::unique_ptr<Executor>> Executor::Create(const session::Session& session, const learn::SkillModel& skills,
                                                   ExecutorOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->session = &session;
  impl->robot = session.shared_robot();
  impl->profile = &session.mapping().profile();
  impl->world = &session.sim_model().world();
  if (!impl->world->task) return InvalidInput("world '" + impl->world->name + "' has no task (docs/worlds.md)");
  impl->task = &*impl->world->task;
  impl->skills = skills;
  impl->opt = options;
  impl->rng = SplitMix64(options.seed * 2654435761u + 1);
  std::vector<std::string> names = options.objects;
  if (names.empty()) {
    for (const sim::Placement& p : impl->task->places) names.push_back(p.object);
  }
  for (const std::string& n : names) {
    const int i = impl->world->FindObject(n);
    if (i < 0 || !impl->task->PlaceOf(n)) return InvalidInput("the task has no object '" + n + "'");
    const learn::ObjectSkill* s = impl->skills.Find(n);
    if (!s) s = &kNoSkill;  // the run fails it with its reason: nothing learned
    for (const learn::GraspCandidate& g : s->grasps) {
      if (std::none_of(impl->profile->arms.begin(), impl->profile->arms.end(),
                       [&](const embody::ArmProfile& a) { return a.name == g.arm; })) {
        return InvalidInput("the skill model's '" + n + "' uses arm '" + g.arm + "', which the robot's profile lacks");
      }
    }
    impl->order.push_back(i);
  }
  for (size_t a = 0; a < impl->profile->arms.size(); ++a) {
    auto chain = kinematics::KinematicChain::Create(impl->robot, impl->profile->arms[a].root, impl->profile->arms[a].tip);
    if (!chain.ok()) return chain.error();
    auto solver = kinematics::MakeIkSolver("deimos", *chain);
    if (!solver.ok()) return solver.error();
    impl->ik.push_back((*solver)->MakeData());
    impl->solvers.push_back(std::move(*solver));
  }
  impl->checker = std::make_unique<sim::CollisionChecker>(session.shared_sim_model());
  // Travel posture: the mapping's rest posture, grippers open, the torso at the stage height
  // (StageTorsos) of the higher surface, where TravelPosture holds the arms above it: at the
  // other stage the torso is lower by at most the surfaces' difference, the arms above the other.
  impl->travel_q = session.mapping().MakeState().last().q;
  impl->torso_dof = impl->profile->torso_dof;
  impl->fk = std::make_unique<kinematics::KinematicsData>(*impl->robot);
  if (impl->torso_dof >= 0) {
    if (!impl->StageTorsos()) impl->fetch_torso = impl->deliver_torso = impl->travel_q[impl->torso_dof];
    const bool target_higher = impl->task->to.X_WF.translation().z() >= impl->task->from.X_WF.translation().z();
    impl->travel_q[impl->torso_dof] = target_higher ? impl->deliver_torso : impl->fetch_torso;
  }
  for (size_t a = 0; a < impl->profile->arms.size(); ++a) {
    const embody::GripperProfile& g = impl->profile->arms[a].gripper;
    for (size_t i = 0; i < g.dofs.size(); ++i) impl->travel_q[g.dofs[i]] = g.open[i];
  }

  impl->cur.X_WB = session.world().X_WB();
  const auto q = session.world().robot_q();
  impl->cur.q.assign(q.begin(), q.end());
  if (impl->torso_dof >= 0) {
    impl->torso_now = impl->cur.q[impl->torso_dof];
    const double v = impl->robot->joint(impl->robot->dofs()[impl->torso_dof].joint).limits.velocity;
    impl->torso_speed = v > 0 ? v : 0.1;
  }
  auto executor = std::unique_ptr<Executor>(new Executor(std::move(impl)));
  // The arms travel ready above the source surface, the tool as the most typical grasp holds
  // it, beside the shoulder: a rest posture hangs the arms forward at counter height.
  executor->impl_->TravelPosture();
  if (executor->impl_->torso_dof >= 0) executor->impl_->travel_q[executor->impl_->torso_dof] = executor->impl_->fetch_torso;
  return executor;
}

void Executor::Next(const session::Session& session, session::Command& command) {
  Impl& m = *impl_;
  // Collisions the robot causes (not those of the configuration the world spawned it in, which
  // it backs out of first).
  for (const sim::Event& e : runs_.empty() ? no_events_ : session.world().events()) {
    if (e.type == sim::EventType::kCollisionBegin && e.value > 0.005) {
      m.Emit({0, m.object >= 0 ? session.sim_model().world().objects[m.object].name : "", "task", "collision",
              session.Describe(e)});
    }
  }
  if (m.stage == Impl::Stage::kStart && runs_.empty() && m.traj.empty()) {
    // First tick: from the configuration the robot stands in (which may be inside the
    // furniture: a rest posture with the arms forward, in a world that puts the robot close to
    // a counter) straight to the travel posture, unchecked; then the first object.
    // If that configuration is in the furniture, the base first backs straight out (the arms
    // slide out level, under whatever stands on the furniture), so that the arms do not sweep
    // the objects off it.
    m.checker->Update(session.world());
    Waypoint w = m.cur;
    const double yaw = YawOf(m.cur.X_WB);
    for (double d = 0; d <= 1.5; d += 0.05) {
      RigidTransform X = m.cur.X_WB;
      X.translation() -= d * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
      if (!m.checker->Check(X, m.cur.q).colliding) {
        w.X_WB = X;
        break;
      }
    }
    if (!w.X_WB.isApprox(m.cur.X_WB)) m.Move({w});
    w.q = m.travel_q;
    if (m.torso_dof >= 0) w.q[m.torso_dof] = m.cur.q[m.torso_dof];
    m.Move({w});
    m.AwaitTorso();  // the robot plans at its travel height
  }
  if (m.next >= m.traj.size()) m.Plan();
  command.source = session::Command::Source::kRobot;
  if (m.next < m.traj.size()) {
    const Waypoint& w = m.traj[m.next++];
    command.X_WB = w.X_WB;
    command.q = w.q;
  } else {
    command.X_WB = m.cur.X_WB;
    command.q = m.cur.q;
  }
  done_ = m.stage == Impl::Stage::kDone && m.next >= m.traj.size();
}

int RunTask(session::Session& session, Executor& executor, record::Recorder* recorder, double max_seconds) {
  session::Command command;
  std::vector<std::string> notes;
  int ticks = 0;
  const int max_ticks = static_cast<int>(max_seconds * session.rate());
  while (!executor.done() && ticks < max_ticks) {
    executor.Next(session, command);
    notes.clear();
    executor.TakeNotes(notes);
    session::RunTick(session, command, recorder, notes);
    ++ticks;
  }
  return ticks;
}

}  // namespace deimos::act
