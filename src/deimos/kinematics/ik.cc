#include "deimos/kinematics/ik.h"

#include "deimos/common/random.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace deimos::kinematics {

std::string_view ToString(IkStatus status) {
  switch (status) {
    case IkStatus::kConverged: return "converged";
    case IkStatus::kBestEffort: return "best_effort";
    case IkStatus::kFailed: return "failed";
  }
  return "unknown";
}

void PoseError(const RigidTransform& X_goal, const RigidTransform& X, double& position_error,
               double& orientation_error) {
  position_error = (X_goal.translation() - X.translation()).norm();
  orientation_error = Eigen::AngleAxisd(Eigen::Matrix3d(X_goal.linear() * X.linear().transpose())).angle();
}

double DofDifference(const ChainDof& dof, double a, double b) {
  const double d = a - b;
  if (dof.type != model::JointType::kContinuous) return d;
  return std::remainder(d, 2 * std::numbers::pi);
}

IkResult IkSolver::Solve(IkData& data, const RigidTransform& X_RT_goal, std::span<const double> q_seed,
                         const IkOptions& options) const {
  const int n = chain_->num_dofs();
  if (static_cast<int>(q_seed.size()) != n) {
    throw std::invalid_argument("IkSolver::Solve(): q_seed has size " + std::to_string(q_seed.size()) +
                                ", expected " + std::to_string(n) + " (the DOFs of " + chain_->Describe() + ")");
  }
  if (!Owns(data)) throw std::invalid_argument("IkSolver::Solve(): data was made by another solver");
  if (!X_RT_goal.matrix().allFinite()) throw std::invalid_argument("IkSolver::Solve(): the goal pose is not finite");
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(q_seed[i])) {
      throw std::invalid_argument("IkSolver::Solve(): q_seed[" + std::to_string(i) + "] (" +
                                  chain_->dofs()[i].name + ") is not finite");
    }
  }
  if (!options.rest_posture.empty() && static_cast<int>(options.rest_posture.size()) != n) {
    throw std::invalid_argument("IkSolver::Solve(): rest_posture has size " +
                                std::to_string(options.rest_posture.size()) + ", expected " + std::to_string(n));
  }
  const auto t0 = std::chrono::steady_clock::now();
  IkResult result = DoSolve(data, X_RT_goal, q_seed, options);
  result.time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

namespace {

using Clock = std::chrono::steady_clock;
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxChainDofs, 1>;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxChainDofs, kMaxChainDofs>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

class DeimosIkData final : public IkData {
 public:
  explicit DeimosIkData(int dofs) : IkData(dofs), last(dofs, 0.0), before_last(dofs, 0.0) {}
  // Teleoperation: the last two solutions of the stream, to predict the next one.
  std::vector<double> last, before_last;
  int history = 0;  // how many of them are valid
};

class DeimosIkSolver final : public IkSolver {
 public:
  explicit DeimosIkSolver(std::shared_ptr<const KinematicChain> chain) : IkSolver(std::move(chain)) {}
  std::string_view name() const override { return "deimos"; }
  std::unique_ptr<IkData> MakeData() const override { return std::make_unique<DeimosIkData>(chain().num_dofs()); }

 private:
  bool Owns(const IkData& data) const override {
    return dynamic_cast<const DeimosIkData*>(&data) != nullptr &&
           static_cast<int>(data.q().size()) == chain().num_dofs();
  }

  struct Eval {
    Vec6 e;  // (position error; rotation vector), root frame
    double position = 0, orientation = 0, cost = 0;
  };

  IkResult DoSolve(IkData& data, const RigidTransform& goal, std::span<const double> seed,
                   const IkOptions& options) const override;
};

IkResult DeimosIkSolver::DoSolve(IkData& data, const RigidTransform& goal, std::span<const double> seed,
                                 const IkOptions& options) const {
  const KinematicChain& c = chain();
  const int n = c.num_dofs();
  const auto start = Clock::now();
  const double w = std::max(0.0, options.orientation_weight);
  const bool position_only = w == 0.0;
  const double w2 = w * w;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  constexpr int kMaxIterations = 100;
  auto& state = static_cast<DeimosIkData&>(data);

  // Bounds: the joint limits, narrowed to seed +- max_joint_step.
  VecN lo(n), hi(n), q_seed(n);
  for (int i = 0; i < n; ++i) {
    const ChainDof& d = c.dofs()[i];
    lo(i) = d.bounded ? d.lower : -kInf;
    hi(i) = d.bounded ? d.upper : kInf;
    q_seed(i) = std::clamp(seed[i], lo(i), hi(i));
    if (std::isfinite(options.max_joint_step)) {
      lo(i) = std::max(lo(i), q_seed(i) - options.max_joint_step);
      hi(i) = std::min(hi(i), q_seed(i) + options.max_joint_step);
    }
  }
  auto clamp_into = [&](VecN& q) {
    for (int i = 0; i < n; ++i) q(i) = std::clamp(q(i), lo(i), hi(i));
  };

  RigidTransform X;
  ChainJacobian J(6, n);
  auto evaluate = [&](const VecN& q, ChainJacobian* jac, Eval& out) {
    c.ForwardKinematics(std::span<const double>(q.data(), n), X, jac);
    out.e.head<3>() = goal.translation() - X.translation();
    const Eigen::AngleAxisd aa(Eigen::Matrix3d(goal.linear() * X.linear().transpose()));
    out.e.tail<3>() = aa.angle() * aa.axis();
    out.position = out.e.head<3>().norm();
    out.orientation = std::abs(aa.angle());
    out.cost = 0.5 * (out.position * out.position + (position_only ? 0.0 : w2 * out.orientation * out.orientation));
  };
  auto converged = [&](const Eval& e) {
    return e.position <= options.position_tolerance &&
           (position_only || e.orientation <= options.orientation_tolerance);
  };

  int iterations = 0;
  VecN dq(n), q_try(n), g(n), gs(n);
  MatN H(n, n), Hs(n, n);
  Eval trial;
  bool locked[kMaxChainDofs];
  // One Levenberg-Marquardt run from q (updated in place) with the damping of Sugihara (2011),
  // lambda = E + bias: globally convergent, no solvability test needed (an unreachable goal ends
  // at the closest point); the bias grows when a step fails to reduce the error. Joints at a
  // bound that a step would push further out are held (an active set). Returns converged.
  auto run = [&](VecN& q, Eval& eval) {
    evaluate(q, &J, eval);
    double bias = 1e-3;
    double stall_reference = eval.cost;
    for (int it = 0, since = 0; it < kMaxIterations; ++it) {
      if (converged(eval)) return true;
      ++iterations;
      H.setZero();
      g.setZero();
      for (int r = 0; r < 6; ++r) {
        const double wr = r < 3 ? 1.0 : (position_only ? 0.0 : w2);
        if (wr == 0.0) continue;
        for (int i = 0; i < n; ++i) {
          g(i) += wr * J(r, i) * eval.e(r);
          for (int k = 0; k <= i; ++k) H(i, k) += wr * J(r, i) * J(r, k);
        }
      }
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < i; ++k) H(k, i) = H(i, k);
      }
      bool improved = false;
      while (bias < 1e8) {
        std::fill(locked, locked + n, false);
        for (int pass = 0; pass < 3; ++pass) {
          Hs = H;
          gs = g;
          for (int i = 0; i < n; ++i) {
            Hs(i, i) += eval.cost + bias;
            if (!locked[i]) continue;
            Hs.row(i).setZero();
            Hs.col(i).setZero();
            Hs(i, i) = 1.0;
            gs(i) = 0.0;
          }
          dq = Hs.ldlt().solve(gs);
          bool more = false;
          for (int i = 0; i < n; ++i) {
            if (locked[i]) continue;
            if ((q(i) <= lo(i) && dq(i) < 0) || (q(i) >= hi(i) && dq(i) > 0)) locked[i] = more = true;
          }
          if (!more) break;
        }
        q_try = q + dq;
        clamp_into(q_try);
        evaluate(q_try, nullptr, trial);
        if (trial.cost < eval.cost) {
          improved = true;
          bias = std::max(bias * 0.1, 1e-9);
          break;
        }
        bias *= 10;
      }
      if (!improved) return false;  // a local minimum for this start
      q = q_try;
      evaluate(q, &J, eval);
      if (++since == 15) {  // stalled: less than 1 % progress in 15 iterations
        if (eval.cost > 0.99 * stall_reference) return converged(eval);
        stall_reference = eval.cost;
        since = 0;
      }
    }
    return converged(eval);
  };

  // A stream continues when the seed is the previous solution; then the first start is the
  // prediction q + (q - q_before): through a singularity the arm keeps going the way it went
  // instead of folding back onto the other branch.
  bool predict = false;
  if (options.teleoperation) {
    bool continues = state.history > 0;
    for (int i = 0; i < n && continues; ++i) continues = seed[i] == state.last[i];
    if (!continues) state.history = 0;
    predict = continues && state.history >= 2;
    // No prediction right after a jump: it would extrapolate the jump.
    for (int i = 0; i < n && predict; ++i) {
      predict = std::abs(DofDifference(c.dofs()[i], state.last[i], state.before_last[i])) < 0.2;
    }
  }

  // Distance of a configuration from the seed: the largest joint change (wrap-aware).
  auto distance = [&](const VecN& a) {
    double d = 0;
    for (int i = 0; i < n; ++i) d = std::max(d, std::abs(DofDifference(c.dofs()[i], a(i), q_seed(i))));
    return d;
  };
  constexpr int kLocalStarts = 8;      // tracking: starts near the seed before searching wider
  constexpr double kNearEnough = 0.2;  // tracking: a solution this close ends the search

  SplitMix64 rng(options.random_seed);
  VecN q(n), best_q = q_seed;
  Eval eval, best;
  evaluate(q_seed, nullptr, best);
  int attempts = 0;
  bool done = false;            // a converged solution is in best_q
  double best_distance = kInf;  // tracking: its distance from the seed
  while (true) {
    // Starts: the prediction, the seed, then random restarts: near the seed at first when
    // tracking, anywhere in the limits otherwise (and when tracking found nothing near).
    const int first_random = predict ? 2 : 1;
    const bool local = options.teleoperation && attempts < first_random + kLocalStarts;
    if (attempts == 0 && predict) {
      for (int i = 0; i < n; ++i) q(i) = q_seed(i) + DofDifference(c.dofs()[i], state.last[i], state.before_last[i]);
      clamp_into(q);
    } else if (attempts < first_random) {
      q = q_seed;
    } else {
      for (int i = 0; i < n; ++i) {
        if (local) {
          const double r = std::min(0.15, options.max_joint_step);
          q(i) = q_seed(i) + rng.Uniform(-r, r);
        } else {
          const double a = std::isfinite(lo(i)) ? lo(i) : q_seed(i) - std::numbers::pi;
          const double b = std::isfinite(hi(i)) ? hi(i) : q_seed(i) + std::numbers::pi;
          q(i) = rng.Uniform(a, b);
        }
      }
      clamp_into(q);
    }
    ++attempts;
    const bool ok = run(q, eval);
    if (ok) {
      // Tracking keeps the converged solution nearest the seed; otherwise the first one.
      const double d = options.teleoperation ? distance(q) : 0.0;
      if (!done || d < best_distance) {
        best = eval;
        best_q = q;
        best_distance = d;
      }
      done = true;
      if (!options.teleoperation || local || best_distance <= kNearEnough) break;
    } else if (!done && eval.cost < best.cost) {
      best = eval;
      best_q = q;
    }
    if (options.max_attempts > 0 && attempts >= options.max_attempts) break;
    if (std::chrono::duration<double>(Clock::now() - start).count() >= options.time_budget) break;
  }

  // Secondary objective, only on a converged solution so it can never cost convergence: a step
  // towards the rest posture (or, when tracking a redundant arm, towards mid-range, away from
  // the limits) projected into the null space of the task Jacobian, then re-converged; kept
  // only if it converges again.
  const bool rest = !options.rest_posture.empty();
  const bool redundant = n > (position_only ? 3 : 6);
  const bool centre = options.teleoperation && !rest && redundant;
  constexpr double kCentreGain = 0.02;  // fraction of the way to mid-range per solve
  constexpr double kCentreStep = 0.03;  // rad or m: the most a joint drifts per solve
  if (done && (rest || centre)) {
    const int rounds = options.teleoperation ? 1 : 20;
    VecN step(n), q2(n);
    Eval e2;
    for (int round = 0; round < rounds; ++round) {
      for (int i = 0; i < n; ++i) {
        const ChainDof& d = c.dofs()[i];
        if (rest) {
          step(i) = options.rest_gain * DofDifference(d, options.rest_posture[i], best_q(i));
        } else {
          if (!d.bounded) {
            step(i) = 0.0;
            continue;
          }
          // Towards mid-range, more strongly the nearer the limit (u = 1 at a limit).
          const double mid = 0.5 * (d.lower + d.upper), half = 0.5 * (d.upper - d.lower);
          const double u = half > 0 ? (best_q(i) - mid) / half : 0.0;
          step(i) = std::clamp(-kCentreGain * half * u * (1 + 8 * u * u * u * u), -kCentreStep, kCentreStep);
        }
      }
      c.ForwardKinematics(std::span<const double>(best_q.data(), n), X, &J);
      const int rows = position_only ? 3 : 6;
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Identity();
      A.topLeftCorner(rows, rows) = J.topRows(rows) * J.topRows(rows).transpose();
      A.diagonal().head(rows).array() += 1e-9;
      Vec6 Jr = Vec6::Zero();
      Jr.head(rows) = J.topRows(rows) * step;
      const Vec6 y = A.ldlt().solve(Jr);  // zero beyond `rows`
      q2 = best_q + step - J.transpose() * y;
      clamp_into(q2);
      if ((q2 - best_q).norm() < 1e-9) break;
      if (!run(q2, e2)) break;
      best_q = q2;
      best = e2;
    }
  }

  // Continuous joints: the representative nearest the seed (same pose, no 2 pi jumps).
  std::vector<double>& out = Solution(data);
  for (int i = 0; i < n; ++i) {
    double v = best_q(i);
    if (c.dofs()[i].type == model::JointType::kContinuous) {
      v = q_seed(i) + DofDifference(c.dofs()[i], v, q_seed(i));
      v = std::clamp(v, lo(i), hi(i));
    }
    out[i] = v;
  }
  if (options.teleoperation) {
    std::swap(state.before_last, state.last);
    std::copy(out.begin(), out.end(), state.last.begin());
    state.history = std::min(state.history + 1, 2);
  }
  IkResult result;
  result.status = converged(best) ? IkStatus::kConverged : IkStatus::kBestEffort;
  result.position_error = best.position;
  result.orientation_error = best.orientation;
  result.iterations = iterations;
  result.attempts = attempts;
  return result;
}

}  // namespace

std::unique_ptr<IkSolver> MakeKdlIkSolver(std::shared_ptr<const KinematicChain> chain, bool restarts);

std::vector<std::string> IkSolverNames() { return {"deimos", "kdl", "kdl-restarts"}; }

Result<std::unique_ptr<IkSolver>> MakeIkSolver(std::string_view name, std::shared_ptr<const KinematicChain> chain) {
  if (name == "deimos") return std::unique_ptr<IkSolver>(std::make_unique<DeimosIkSolver>(std::move(chain)));
  if (name == "kdl" || name == "kdl-restarts") {
    for (int j : chain->model_joints()) {
      if (chain->model().joint(j).mimic) {
        return Error{ErrorCode::kUnsupported, "the kdl solvers cannot solve " + chain->Describe() + ": joint '" +
                                                  chain->model().joint(j).name + "' is a mimic joint"};
      }
    }
    return MakeKdlIkSolver(std::move(chain), name == "kdl-restarts");
  }
  std::string names;
  for (const std::string& s : IkSolverNames()) names += (names.empty() ? "" : ", ") + s;
  return InvalidInput("unknown IK solver '" + std::string(name) + "' (solvers: " + names + ")");
}

}  // namespace deimos::kinematics
