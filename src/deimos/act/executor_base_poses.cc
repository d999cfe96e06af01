// Where the base stands: the candidates (the skill model's, or the heuristic's) for fetching and
// for delivering, each checked for collisions, reach and a path.
#include <algorithm>
#include <cmath>

#include "deimos/act/executor_internal.h"
#include "deimos/learn/learner.h"

namespace deimos::act {

using namespace internal;

// Candidate base poses (world) around frame X_WF: the skill's, most typical first, then its fit's
// samples; or, heuristically, poses facing the frame's edge, clear of it.
std::vector<RigidTransform> Executor::Impl::Candidates(const RigidTransform& X_WF, const learn::PlanarGaussian& fit,
                                       std::vector<learn::Planar> known) {
  std::vector<RigidTransform> out;
  const int max = opt.base_poses == BasePoses::kHeuristic ? opt.max_heuristic_candidates : opt.max_base_candidates;
  if (opt.base_poses == BasePoses::kHeuristic) {
    // What one writes by hand from the robot's shape: stand facing the surface's edge, just
    // clear of it, the object in front; samples around that, the nearest to it first.
    const double front = profile->BaseFront();  // the base's front from its frame (the footprint's), or a guess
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

std::vector<std::pair<RigidTransform, std::string>> Executor::Impl::Cleared(const RigidTransform& X_WF,
                                                                           const RigidTransform& X_WB,
                                                                           std::span<const double> q, std::string& blocked) {
  const sim::Collision col = checker->CheckLinks(X_WB, q, body_links, opt.base_margin);
  if (!col.colliding) return {{X_WB, ""}};
  blocked = Describe(session->sim_model(), col);
  if (!(opt.clear_step > 0) || !(opt.clear_max > 0)) return {};
  if (clear_steps.empty()) {
    // Back from the edge (-x) or along it, not into it: a base under a table's top reaches out of
    // its leg backwards or sideways. Nearest first, backwards first among equals.
    const int n = static_cast<int>(opt.clear_max / opt.clear_step + 1e-9);
    for (int i = 0; i <= n; ++i) {
      for (int j = -n; j <= n; ++j) {
        const Eigen::Vector2d d(-i * opt.clear_step, j * opt.clear_step);
        if ((i || j) && d.norm() <= opt.clear_max + 1e-9) clear_steps.push_back(d);
      }
    }
    std::stable_sort(clear_steps.begin(), clear_steps.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return a.norm() < b.norm() - 1e-9 || (std::abs(a.norm() - b.norm()) <= 1e-9 && a.x() < b.x());
    });
  }
  // The nearest free pose mostly backwards, mostly to the left and mostly to the right: the arm
  // may not reach from the nearest.
  std::vector<std::pair<RigidTransform, std::string>> out;
  bool found[3] = {false, false, false};
  for (const Eigen::Vector2d& d : clear_steps) {
    const int sector = std::abs(d.y()) <= -d.x() ? 0 : d.y() > 0 ? 1 : 2;
    if (found[sector]) continue;
    RigidTransform X = X_WB;
    X.translation() += X_WF.linear() * Eigen::Vector3d(d.x(), d.y(), 0);
    if (checker->CheckLinks(X, q, body_links, opt.base_margin).colliding) continue;
    found[sector] = true;
    char buf[64];
    std::snprintf(buf, sizeof buf, "moved %.2f m back, %.2f m along, clear of ", -d.x(), d.y());
    out.push_back({X, buf + blocked});
    if (out.size() == 3) break;
  }
  return out;
}

bool Executor::Impl::Clear(const RigidTransform& X_WF, const RigidTransform& X_WB, std::span<const double> q,
                           const std::string& stage_name, int limit, int& tried, int& counted,
                           const std::function<bool(const RigidTransform&, const std::string&)>& take) {
  std::string blocked;
  const std::vector<std::pair<RigidTransform, std::string>> free = Cleared(X_WF, X_WB, q, blocked);
  if (free.empty()) {
    ++tried;
    ++counted;
    Emit({0, run().object, stage_name, "base_rejected", blocked, tried, X_WB.translation().x(), X_WB.translation().y(),
          YawOf(X_WB)});
    return false;
  }
  for (const auto& [X, moved] : free) {
    if (tried >= limit) break;
    if (take(X, moved)) return true;
  }
  return false;
}

void Executor::Impl::FetchBase() {
  // A torso that rises for a higher source rises before the drive, as for the first object
  // (the base's path is checked with the robot as it stands: a torso still at a lower target's
  // height holds the idle arm into a high shelf's edge); one that comes down does so on the way.
  if (RiseFirst(fetch_torso)) return;
  checker->Update(state());
  const RigidTransform X_WO_ = GraspFrame();
  rest_height = state().ObjectPose(object).translation().z() - task->from.X_WF.translation().z();
  std::vector<learn::Planar> known;
  for (const learn::GraspCandidate& g : skill->grasps) known.push_back(g.base);
  const RigidTransform X_WF = learn::EdgeFrame(task->from, X_WO_.translation());
  const std::vector<RigidTransform> cands = Candidates(X_WF, skill->grasp_base, known);
  int tried = 0;
  // One candidate (moved clear of the furniture: `moved`) with the grasp g; true when it was taken.
  auto take = [&](RigidTransform X_WB, const learn::GraspCandidate& g, const std::string& moved) {
    ++tried;
    ++run().fetch_candidates;
    std::string why;
    std::vector<double> q = travel_q;
    const int a = ArmIndex(g.arm, X_WB, X_WO_);
    sim::Collision col = checker->Check(X_WB, q, {}, {}, opt.base_margin);
    const bool tucked = TuckIdle(a, X_WB, q, col, {});
    if (col.colliding) why = Describe(session->sim_model(), col);
    std::vector<double> cg, cp, cl;
    const RigidTransform X_WC = X_WO_ * g.X_OC;
    const RigidTransform X_WC_pre = Pregrasp(X_WC, X_WO_, g);
    const RigidTransform X_WC_lift = Lifted(X_WC, g.lift);
    // Out of reach at the travel height, the torso higher (a source at the top of what the
    // people reached: they stood on tiptoe): Approach waits for it, Descend comes down from it.
    std::vector<double> q_at = q;
    double torso_here = torso_dof >= 0 ? q[torso_dof] : 0;
    if (why.empty()) {
      const bool reached = RaisedTorso(opt.fetch_torso_raises, torso_here, [&](double torso) {
        q_at = q;
        if (torso_dof >= 0) q_at[torso_dof] = torso;
        return Ik(a, X_WB, q_at, X_WC_pre, cp) && Ik(a, X_WB, WithArm(q_at, a, cp), X_WC, cg) &&
               Ik(a, X_WB, WithArm(q_at, a, cg), X_WC_lift, cl);
      });
      if (!reached) why = "arm pose unreachable";
    }
    if (why.empty() && q_at != q) {
      const sim::Collision risen = checker->Check(X_WB, q_at, {}, {}, opt.base_margin);
      if (risen.colliding) why = "the torso raised: " + Describe(session->sim_model(), risen);
    }
    if (why.empty()) {
      const std::vector<int> ignore{object};
      const sim::Collision cc = checker->Check(X_WB, WithArm(q_at, a, cg), {}, ignore, 0.0);
      if (cc.colliding) why = "at the grasp " + Describe(session->sim_model(), cc);
    }
    if (why.empty()) {
      // The approach from the pre-grasp and the lift, as Approach and Close will take them (a
      // base backed out of the furniture reaches the grasp, but the arm can flip on the way).
      Obstacles touch;  // as Approach checks it
      touch.margin = 0.0;
      touch.ignore = {object};
      std::vector<Waypoint> line;
      std::string not_along;
      if (!Line(a, X_WB, WithArm(q_at, a, cp), X_WC, touch, line, not_along)) {
        why = "approach: " + not_along;
      } else if (std::vector<Waypoint> up; !LiftLine(a, X_WB, line.back().q, g, up, not_along)) {
        why = "lift: " + not_along;
      }
    }
    Result<BasePlan> path = InvalidInput("");
    if (why.empty()) {
      Obstacles o;
      o.margin = opt.base_margin;
      path = PlanBase(*checker, cur.X_WB, X_WB, tucked ? q : cur.q, o, opt.base_plan);
      if (!path.ok()) why = "no base path: " + path.error().message;
    }
    if (why.empty() && tucked) IdleArmsTo(a, q, {}, why);
    const double yaw = YawOf(X_WB);
    if (!why.empty()) {
      Emit({0, run().object, "fetch", "base_rejected", why, tried, X_WB.translation().x(), X_WB.translation().y(), yaw});
      return false;
    }
    Emit({0, run().object, "fetch", "base_pose", moved, tried, X_WB.translation().x(), X_WB.translation().y(), yaw});
    if (torso_dof >= 0) travel_q[torso_dof] = torso_here;  // this object's; StartObject sets the next one's
    arm = a;
    grasp = &g;
    std::vector<Waypoint> drive;
    for (size_t i = 1; i < path->path.size(); ++i) drive.push_back({path->path[i], tucked ? q : travel_q});
    Move(drive);
    stage = Stage::kApproach;
    return true;
  };
  for (size_t c = 0; c < cands.size() && tried < static_cast<int>(cands.size()); ++c) {
    RigidTransform X_WB = cands[c];
    X_WB.translation().z() = cur.X_WB.translation().z();
    // The grasp to reach: the candidate's own (skill order), or the most typical one.
    const learn::GraspCandidate& g =
        (opt.base_poses == BasePoses::kSkills && c < skill->grasps.size()) ? *NthTypical(c) : *NthTypical(0);
    if (Clear(X_WF, X_WB, travel_q, "fetch", static_cast<int>(cands.size()), tried, run().fetch_candidates,
              [&](const RigidTransform& X, const std::string& moved) { return take(X, g, moved); })) {
      return;
    }
  }
  Fail("fetch", "no_base_pose", "no base pose found (" + std::to_string(tried) + " candidates tried)");
}

// A torso below `torso`: there now (the travel height), before anything else; true when it rose.
bool Executor::Impl::RiseFirst(double torso) {
  if (torso_dof < 0 || torso <= torso_now + 1e-9) return false;
  travel_q[torso_dof] = torso;
  AwaitTorso();
  return true;
}

// Whether `reach` holds at the torso height `torso` or, failing that, at one of `raises`
// heights evenly up to the torso's upper limit (the robot is free to rise where the people of
// the demonstrations stood lower); `torso` becomes the one that held.
bool Executor::Impl::RaisedTorso(int raises, double& torso, const std::function<bool(double)>& reach) const {
  if (reach(torso)) return true;
  if (torso_dof < 0) return false;
  const model::Dof& d = robot->dofs()[torso_dof];
  if (!d.bounded || d.upper <= torso + 1e-3) return false;
  const double from = torso;
  for (int k = 1; k <= raises; ++k) {
    torso = from + (d.upper - from) * k / raises;
    if (reach(torso)) return true;
  }
  torso = from;
  return false;
}

// The n-th most typical grasp of the skill (its base nearest the fit's mean).
const learn::GraspCandidate* Executor::Impl::NthTypical(size_t n) {
  std::vector<const learn::GraspCandidate*> v;
  for (const learn::GraspCandidate& g : skill->grasps) v.push_back(&g);
  std::stable_sort(v.begin(), v.end(), [&](auto* a, auto* b) {
    return skill->grasp_base.Distance2(a->base) < skill->grasp_base.Distance2(b->base);
  });
  return v[std::min(n, v.size() - 1)];
}

// The arm a candidate uses: the skill's; for heuristic poses, the arm on the object's side.
int Executor::Impl::ArmIndex(const std::string& name, const RigidTransform& X_WB, const RigidTransform& X_WO) const {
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

void Executor::Impl::DeliverBase() {
  // A torso that rises for a higher target rises before the drive (the object goes up, away
  // from the source), so that the robot arrives as it was checked; one that comes down does so
  // at the target (Descend), where the object is above the surface.
  if (RiseFirst(deliver_torso)) return;
  checker->Update(state());
  if (!raised_carried && opt.raise_carried) {
    raised_carried = true;
    if (RaiseCarried()) return;
  }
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
  auto take = [&](RigidTransform X_WB, std::string moved) {
    ++tried;
    ++run().deliver_candidates;
    std::string why;
    std::vector<double> q = cur.q;
    sim::Collision col = checker->Check(X_WB, q, held, {}, opt.base_margin);
    const bool tucked = TuckIdle(arm, X_WB, q, col, held);
    // The arm that does nothing, folded, still into the target's front (a base standing as close
    // as the people's did, the fold in front of it): the base steps back until it clears.
    if (opt.back_idle) BackIdle(arm, X_WE, X_WB, q, col, held, moved);
    if (col.colliding) why = Describe(session->sim_model(), col);
    const double turn = std::remainder(YawOf(X_WB) - YawOf(cur.X_WB), 2 * M_PI);
    std::vector<double> cp, cl;
    double torso_here = deliver_torso;
    if (why.empty()) {
      // IK from the base's new pose, the torso where it will be there: the tool turned with the
      // base. Out of reach at the demonstrations' torso height, the torso higher (a target above
      // what the people could reach standing where this base stands): the robot is free to
      // rise, Descend takes it there.
      const RigidTransform X_WC = PlaceTool(p, turn);
      const bool reached = RaisedTorso(opt.torso_raises, torso_here, [&](double torso) {
        std::vector<double> q_at = q;
        if (torso_dof >= 0) q_at[torso_dof] = torso;
        return Ik(arm, X_WB, q_at, Lifted(X_WC, opt.place_above), cp) && Ik(arm, X_WB, WithArm(q_at, arm, cp), X_WC, cl);
      });
      if (!reached) why = "arm pose unreachable";
    }
    if (why.empty() && torso_dof >= 0 && std::abs(torso_here - q[torso_dof]) > 1e-9) {
      // The robot as it will stand there once the torso is at the target's height (the idle arm
      // lowered with it onto a high counter).
      std::vector<double> q_at = q;
      q_at[torso_dof] = torso_here;
      const sim::Collision there = checker->Check(X_WB, q_at, held, {}, opt.base_margin);
      if (there.colliding) why = "at the target's torso height " + Describe(session->sim_model(), there);
    }
    Result<BasePlan> path = InvalidInput("");
    if (why.empty()) {
      Obstacles o;
      o.held = held;
      o.margin = opt.base_margin;
      path = PlanBase(*checker, cur.X_WB, X_WB, q, o, opt.base_plan);
      if (!path.ok()) why = "no base path: " + path.error().message;
    }
    if (why.empty() && tucked) IdleArmsTo(arm, q, held, why);
    if (!why.empty()) {
      Emit({0, run().object, "deliver", "base_rejected", why, tried, X_WB.translation().x(), X_WB.translation().y(),
            YawOf(X_WB)});
      return false;
    }
    deliver_torso = torso_here;
    Emit({0, run().object, "deliver", "base_pose", moved, tried, X_WB.translation().x(), X_WB.translation().y(), YawOf(X_WB)});
    std::vector<Waypoint> drive;
    for (size_t i = 1; i < path->path.size(); ++i) drive.push_back({path->path[i], tucked ? q : cur.q});
    Move(drive);
    stage = Stage::kDescend;
    return true;
  };
  for (size_t c = 0; c < cands.size() && tried < static_cast<int>(cands.size()); ++c) {
    RigidTransform X_WB = cands[c];
    X_WB.translation().z() = cur.X_WB.translation().z();
    if (Clear(X_WE, X_WB, cur.q, "deliver", static_cast<int>(cands.size()), tried, run().deliver_candidates, take)) return;
  }
  Fail("deliver", "no_base_pose", "no base pose found (" + std::to_string(tried) + " candidates tried)");
}

}  // namespace deimos::act
