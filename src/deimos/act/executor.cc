#include "deimos/act/executor.h"
#include "deimos/act/executor_internal.h"

#include <algorithm>
#include <optional>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "deimos/common/random.h"
#include "deimos/learn/learner.h"
#include "deimos/record/recorder.h"

namespace deimos::act {

using namespace internal;


std::string ActEvent::ToJson() const {
  nlohmann::json j = {{"type", "act"}, {"t", time}, {"stage", stage}, {"what", what}};
  if (!object.empty()) j["object"] = object;
  if (!reason.empty()) j["reason"] = reason;
  if (tried > 0) j["tried"] = tried;
  if (what == "base_pose" || what == "base_rejected") j["base"] = {x, y, yaw};
  return j.dump();
}

const learn::ObjectSkill kNoSkill{};

void Executor::Impl::Emit(ActEvent e) {
  e.time = now();
  self->notes_.push_back(e.ToJson());
  self->events_.push_back(std::move(e));
}

void Executor::Impl::Fail(const std::string& stage_name, const std::string& what, const std::string& reason) {
  Emit({0, world->objects[object].name, stage_name, what, reason});
  if (run().failure.empty()) {
    run().failure_stage = stage_name;
    run().failure = what;
  }
  stage = Stage::kRecover;
}

// IK for arm `a` with the tool centre at X_WC, the base at X_WB and the rest of the robot at q
// (model), seeded by the arm's configuration in q. Writes the chain configuration into out.
bool Executor::Impl::Ik(int a, const RigidTransform& X_WB, std::span<const double> q, const RigidTransform& X_WC,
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
RigidTransform Executor::Impl::ToolNow(int a) {
  kinematics::ForwardKinematics(*robot, *fk, cur.q, cur.X_WB);
  return fk->X_WL(chain(a).tip_link()) * profile->arms[a].X_TC;
}

std::vector<double> Executor::Impl::WithArm(std::span<const double> q, int a, const std::vector<double>& chain_q) const {
  std::vector<double> m(q.begin(), q.end());
  chain(a).ToModel(chain_q, m);
  return m;
}

// Waypoints along a straight line of the tool from where q puts it to X_WC_to (1 cm apart),
// each checked against `obstacles`. False when IK fails or something collides.
bool Executor::Impl::Line(int a, const RigidTransform& X_WB, const std::vector<double>& q, const RigidTransform& X_WC_to,
          const Obstacles& obstacles, std::vector<Waypoint>& out, std::string& why, double unchecked,
          double unchecked_end) {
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
void Executor::Impl::Move(const std::vector<Waypoint>& path) {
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

void Executor::Impl::AdvanceTorso(Waypoint& w) {
  if (torso_dof < 0) return;
  const double step = 0.9 * torso_speed / session->rate();
  const double target = travel_q[torso_dof];
  torso_now += std::clamp(target - torso_now, -step, step);
  w.q[torso_dof] = torso_now;
}

// Waits until the torso is at its travel height.
void Executor::Impl::AwaitTorso() {
  if (torso_dof < 0) return;
  while (std::abs(torso_now - travel_q[torso_dof]) > 1e-9) {
    Waypoint w = cur;
    AdvanceTorso(w);
    traj.push_back(w);
    cur = w;
  }
}

void Executor::Impl::Wait(double seconds) {
  const int n = static_cast<int>(std::ceil(seconds * session->rate()));
  for (int i = 0; i < n; ++i) {
    AdvanceTorso(cur);
    traj.push_back(cur);
  }
}

void Executor::Impl::SetGripper(double closure) {
  const embody::GripperProfile& g = profile->arms[arm].gripper;
  Waypoint w = cur;
  for (size_t i = 0; i < g.dofs.size(); ++i) w.q[g.dofs[i]] = g.open[i] + closure * (g.closed[i] - g.open[i]);
  Move({w});
  Wait(opt.settle);
}

bool Executor::Impl::PlanArmTo(int a, const std::vector<double>& goal_chain, const Obstacles& obstacles, std::string& why) {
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
  impl->body_links = session.mapping().BodyLinks();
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
  return session::Run(session, executor, recorder, {}, static_cast<int>(max_seconds * session.rate()));
}

}  // namespace deimos::act
