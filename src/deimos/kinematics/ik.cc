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
  if (!options.max_step_per_dof.empty() && static_cast<int>(options.max_step_per_dof.size()) != n) {
    throw std::invalid_argument("IkSolver::Solve(): max_step_per_dof has size " +
                                std::to_string(options.max_step_per_dof.size()) + ", expected " + std::to_string(n));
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
  explicit DeimosIkData(int dofs) : IkData(dofs), last(dofs, 0.0), before_last(dofs, 0.0), toward(dofs, 0.0) {}
  // Teleoperation: the last two solutions of the stream, to predict the next one.
  std::vector<double> last, before_last;
  int history = 0;  // how many of them are valid
  // Reconfiguring at bounded speed (max_step_per_dof): the configuration the arm is going to.
  std::vector<double> toward;
  bool reconfiguring = false;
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

  IkResult DoSolve(IkData& data, const RigidTransform& goal, std::span<const double> seed,
                   const IkOptions& options) const override;
};

// A configuration's error against the goal.
struct Eval {
  Vec6 e;  // (position error; rotation vector), root frame
  double position = 0, orientation = 0, cost = 0;
};

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxIterations = 100;  // per Levenberg-Marquardt run
constexpr int kLocalStarts = 8;      // tracking: starts near the seed before searching wider
constexpr double kNearEnough = 0.2;  // tracking: a solution this close to the seed ends the search
constexpr double kLocalRadius = 0.15;  // rad or m: how far from the seed the local starts go
constexpr double kJumpBeforePrediction = 0.2;  // rad or m: a larger step of the stream is a jump, not a motion
constexpr double kBarrierGain = 0.002;  // tracking: the push away from the limits (TrackingStep)
constexpr double kCentreStep = 0.03;    // rad or m: the most a joint is pushed per solve
constexpr int kTrackingRounds = 1;      // null-space steps per tracking solve

// One solve: the chain, the goal, the bounds (the limits narrowed to seed +- max_joint_step) and
// the scratch its Levenberg-Marquardt runs share (fixed-size, on the stack).
class Problem {
 public:
  Problem(const KinematicChain& chain, const RigidTransform& goal, std::span<const double> seed, const IkOptions& options)
      : c_(chain), goal_(goal), options_(options), n_(chain.num_dofs()), lo_(n_), hi_(n_), q_seed_(n_), J_(6, n_),
        dq_(n_), q_try_(n_), g_(n_), gs_(n_), H_(n_, n_), Hs_(n_, n_) {
    const double w = std::max(0.0, options.orientation_weight);
    position_only_ = w == 0.0;
    w2_ = w * w;
    for (int i = 0; i < n_; ++i) {
      const ChainDof& d = c_.dofs()[i];
      lo_(i) = d.bounded ? d.lower : -kInf;
      hi_(i) = d.bounded ? d.upper : kInf;
      q_seed_(i) = std::clamp(seed[i], lo_(i), hi_(i));
      if (std::isfinite(options.max_joint_step)) {
        lo_(i) = std::max(lo_(i), q_seed_(i) - options.max_joint_step);
        hi_(i) = std::min(hi_(i), q_seed_(i) + options.max_joint_step);
      }
    }
  }

  int n() const { return n_; }
  bool position_only() const { return position_only_; }
  double lo(int i) const { return lo_(i); }
  double hi(int i) const { return hi_(i); }
  const VecN& q_seed() const { return q_seed_; }
  int iterations() const { return iterations_; }
  const KinematicChain& chain() const { return c_; }

  void ClampInto(VecN& q) const {
    for (int i = 0; i < n_; ++i) q(i) = std::clamp(q(i), lo_(i), hi_(i));
  }

  void Evaluate(const VecN& q, ChainJacobian* jac, Eval& out) {
    c_.ForwardKinematics(std::span<const double>(q.data(), n_), X_, jac);
    out.e.head<3>() = goal_.translation() - X_.translation();
    const Eigen::AngleAxisd aa(Eigen::Matrix3d(goal_.linear() * X_.linear().transpose()));
    out.e.tail<3>() = aa.angle() * aa.axis();
    out.position = out.e.head<3>().norm();
    out.orientation = std::abs(aa.angle());
    out.cost = 0.5 * (out.position * out.position + (position_only_ ? 0.0 : w2_ * out.orientation * out.orientation));
  }

  bool Converged(const Eval& e) const {
    return e.position <= options_.position_tolerance && (position_only_ || e.orientation <= options_.orientation_tolerance);
  }

  // The largest joint change from the seed (wrap-aware).
  double Distance(const VecN& a) const {
    double d = 0;
    for (int i = 0; i < n_; ++i) d = std::max(d, std::abs(DofDifference(c_.dofs()[i], a(i), q_seed_(i))));
    return d;
  }

  // The task Jacobian at q (for the null-space step).
  const ChainJacobian& JacobianAt(const VecN& q) {
    c_.ForwardKinematics(std::span<const double>(q.data(), n_), X_, &J_);
    return J_;
  }

  // One Levenberg-Marquardt run from q (updated in place) with the damping of Sugihara (2011),
  // lambda = E + bias: globally convergent, no solvability test needed (an unreachable goal ends
  // at the closest point); the bias grows when a step fails to reduce the error. Joints at a
  // bound that a step would push further out are held (an active set). Returns converged.
  bool Run(VecN& q, Eval& eval) {
    Evaluate(q, &J_, eval);
    double bias = 1e-3;
    double stall_reference = eval.cost;
    for (int it = 0, since = 0; it < kMaxIterations; ++it) {
      if (Converged(eval)) return true;
      ++iterations_;
      NormalEquations(eval);
      if (!Step(q, eval, bias)) return false;  // a local minimum for this start
      q = q_try_;
      Evaluate(q, &J_, eval);
      if (++since == 15) {  // stalled: less than 1 % progress in 15 iterations
        if (eval.cost > 0.99 * stall_reference) return Converged(eval);
        stall_reference = eval.cost;
        since = 0;
      }
    }
    return Converged(eval);
  }

 private:
  // H = Jᵀ W J and g = Jᵀ W e, W weighting the rotation rows by w² (0 when position only).
  void NormalEquations(const Eval& eval) {
    H_.setZero();
    g_.setZero();
    for (int r = 0; r < 6; ++r) {
      const double wr = r < 3 ? 1.0 : (position_only_ ? 0.0 : w2_);
      if (wr == 0.0) continue;
      for (int i = 0; i < n_; ++i) {
        g_(i) += wr * J_(r, i) * eval.e(r);
        for (int k = 0; k <= i; ++k) H_(i, k) += wr * J_(r, i) * J_(r, k);
      }
    }
    for (int i = 0; i < n_; ++i) {
      for (int k = 0; k < i; ++k) H_(k, i) = H_(i, k);
    }
  }

  // A damped step from q that lowers the cost into q_try_ (raising the bias until one does);
  // false when none does before the bias gives up.
  bool Step(const VecN& q, const Eval& eval, double& bias) {
    while (bias < 1e8) {
      std::fill(locked_, locked_ + n_, false);
      for (int pass = 0; pass < 3; ++pass) {
        Hs_ = H_;
        gs_ = g_;
        for (int i = 0; i < n_; ++i) {
          Hs_(i, i) += eval.cost + bias;
          if (!locked_[i]) continue;
          Hs_.row(i).setZero();
          Hs_.col(i).setZero();
          Hs_(i, i) = 1.0;
          gs_(i) = 0.0;
        }
        dq_ = Hs_.ldlt().solve(gs_);
        bool more = false;
        for (int i = 0; i < n_; ++i) {
          if (locked_[i]) continue;
          if ((q(i) <= lo_(i) && dq_(i) < 0) || (q(i) >= hi_(i) && dq_(i) > 0)) locked_[i] = more = true;
        }
        if (!more) break;
      }
      q_try_ = q + dq_;
      ClampInto(q_try_);
      Evaluate(q_try_, nullptr, trial_);
      if (trial_.cost < eval.cost) {
        bias = std::max(bias * 0.1, 1e-9);
        return true;
      }
      bias *= 10;
    }
    return false;
  }

  const KinematicChain& c_;
  const RigidTransform& goal_;
  const IkOptions& options_;
  const int n_;
  bool position_only_ = false;
  double w2_ = 0;
  VecN lo_, hi_, q_seed_;
  RigidTransform X_;
  ChainJacobian J_;
  VecN dq_, q_try_, g_, gs_;
  MatN H_, Hs_;
  Eval trial_;
  bool locked_[kMaxChainDofs];
  int iterations_ = 0;
};

// A stream continues when the seed is the previous solution; then the first start is the
// prediction q + (q - q_before): through a singularity the arm keeps going the way it went
// instead of folding back onto the other branch. No prediction right after a jump: it would
// extrapolate the jump.
bool PredictsFromHistory(const KinematicChain& c, DeimosIkData& state, std::span<const double> seed,
                         const IkOptions& options) {
  if (!options.teleoperation) return false;
  const int n = c.num_dofs();
  bool continues = state.history > 0;
  for (int i = 0; i < n && continues; ++i) continues = seed[i] == state.last[i];
  if (!continues) {
    state.history = 0;
    state.reconfiguring = false;
  }
  bool predict = continues && state.history >= 2;
  for (int i = 0; i < n && predict; ++i) {
    predict = std::abs(DofDifference(c.dofs()[i], state.last[i], state.before_last[i])) < kJumpBeforePrediction;
  }
  return predict;
}

// What the multi-start search found.
struct Found {
  VecN q;
  Eval eval;
  int attempts = 0;
  bool converged = false;  // q is a converged solution
};

// Starts: the prediction, the seed, then random restarts: near the seed at first when tracking,
// anywhere in the limits otherwise (and when tracking found nothing near). Tracking keeps the
// converged solution nearest the seed; otherwise the first one; unconverged, the lowest cost.
Found Search(Problem& p, const DeimosIkData& state, bool predict, const IkOptions& options, Clock::time_point start) {
  const int n = p.n();
  const KinematicChain& c = p.chain();
  SplitMix64 rng(options.random_seed);
  VecN q(n);
  Found best{p.q_seed(), {}, 0, false};
  p.Evaluate(p.q_seed(), nullptr, best.eval);
  Eval eval;
  double best_distance = kInf;  // tracking: the converged solution's distance from the seed
  while (true) {
    const int first_random = predict ? 2 : 1;
    const bool local = options.teleoperation && best.attempts < first_random + kLocalStarts;
    // Reconfiguring: after the starts near the seed, the configuration the arm is going to.
    const bool toward = state.reconfiguring && best.attempts == first_random + kLocalStarts;
    if (toward) {
      for (int i = 0; i < n; ++i) q(i) = state.toward[i];
      p.ClampInto(q);
    } else if (best.attempts == 0 && predict) {
      for (int i = 0; i < n; ++i) q(i) = p.q_seed()(i) + DofDifference(c.dofs()[i], state.last[i], state.before_last[i]);
      p.ClampInto(q);
    } else if (best.attempts < first_random) {
      q = p.q_seed();
    } else {
      for (int i = 0; i < n; ++i) {
        if (local) {
          const double r = std::min(kLocalRadius, options.max_joint_step);
          q(i) = p.q_seed()(i) + rng.Uniform(-r, r);
        } else {
          const double a = std::isfinite(p.lo(i)) ? p.lo(i) : p.q_seed()(i) - std::numbers::pi;
          const double b = std::isfinite(p.hi(i)) ? p.hi(i) : p.q_seed()(i) + std::numbers::pi;
          q(i) = rng.Uniform(a, b);
        }
      }
      p.ClampInto(q);
    }
    ++best.attempts;
    if (p.Run(q, eval)) {
      const double d = options.teleoperation ? p.Distance(q) : 0.0;
      if (!best.converged || d < best_distance) {
        best.eval = eval;
        best.q = q;
        best_distance = d;
      }
      best.converged = true;
      if (!options.teleoperation || local || toward || best_distance <= kNearEnough) break;
    } else if (!best.converged && eval.cost < best.eval.cost) {
      best.eval = eval;
      best.q = q;
    }
    if (options.max_attempts > 0 && best.attempts >= options.max_attempts) break;
    if (std::chrono::duration<double>(Clock::now() - start).count() >= options.time_budget) break;
  }
  return best;
}

// The null-space step of a tracked redundant arm (teleoperation, no rest posture): back towards
// the seed (a converged solution may have wandered along the self-motion, which the tip does not
// need: at a singularity two rolls can turn against each other for free) plus a push away from
// the limits, the gradient of the barrier sum_i 1 / (1 - u_i^2) (u = -1 .. 1 from limit to
// limit): negligible mid-range, dominant near a limit, so the arm slides along its self-motion
// away from whichever joint is closing in on its limit. The push keeps its direction and its
// largest joint change is at most kCentreStep.
void TrackingStep(const Problem& p, const IkOptions& options, const VecN& q, VecN& step) {
  const int n = p.n();
  double share = 1;  // of the push: its largest joint change within kCentreStep and a quarter of a bounded frame
  for (int i = 0; i < n; ++i) {
    const ChainDof& d = p.chain().dofs()[i];
    step(i) = 0.0;
    if (!d.bounded || d.upper <= d.lower) continue;
    const double mid = 0.5 * (d.lower + d.upper), half = 0.5 * (d.upper - d.lower);
    const double u = std::clamp((q(i) - mid) / half, -0.999, 0.999);
    const double w = 1 - u * u;
    step(i) = -kBarrierGain * half * 2 * u / (w * w);
    double most = kCentreStep;
    if (!options.max_step_per_dof.empty()) most = std::min(most, 0.25 * options.max_step_per_dof[i]);
    if (std::abs(step(i)) > most) share = std::min(share, most / std::abs(step(i)));
  }
  step *= share;
  for (int i = 0; i < n; ++i) step(i) += DofDifference(p.chain().dofs()[i], p.q_seed()(i), q(i));
}

// Secondary objective, only on a converged solution so it can never cost convergence: a step
// towards the rest posture (or, when tracking a redundant arm, TrackingStep) projected into the
// null space of the task Jacobian, then re-converged; kept only if it converges again.
void RefineInNullSpace(Problem& p, const IkOptions& options, Found& found) {
  const int n = p.n();
  const bool rest = !options.rest_posture.empty();
  const bool redundant = n > (p.position_only() ? 3 : 6);
  const bool centre = options.teleoperation && !rest && redundant;
  if (!found.converged || !(rest || centre)) return;
  const int rounds = options.teleoperation ? kTrackingRounds : 20;
  VecN step(n), q2(n);
  Eval e2;
  for (int round = 0; round < rounds; ++round) {
    if (rest) {
      for (int i = 0; i < n; ++i) {
        step(i) = options.rest_gain * DofDifference(p.chain().dofs()[i], options.rest_posture[i], found.q(i));
      }
    } else {
      TrackingStep(p, options, found.q, step);
    }
    const ChainJacobian& J = p.JacobianAt(found.q);
    const int rows = p.position_only() ? 3 : 6;
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Identity();
    A.topLeftCorner(rows, rows) = J.topRows(rows) * J.topRows(rows).transpose();
    A.diagonal().head(rows).array() += 1e-9;
    Vec6 Jr = Vec6::Zero();
    Jr.head(rows) = J.topRows(rows) * step;
    const Vec6 y = A.ldlt().solve(Jr);  // zero beyond `rows`
    q2 = found.q + step - J.transpose() * y;
    p.ClampInto(q2);
    if ((q2 - found.q).norm() < 1e-9) break;
    if (!p.Run(q2, e2)) break;
    found.q = q2;
    found.eval = e2;
  }
}

IkResult DeimosIkSolver::DoSolve(IkData& data, const RigidTransform& goal, std::span<const double> seed,
                                 const IkOptions& options) const {
  const auto start = Clock::now();
  const KinematicChain& c = chain();
  const int n = c.num_dofs();
  auto& state = static_cast<DeimosIkData&>(data);
  Problem p(c, goal, seed, options);
  const bool predict = PredictsFromHistory(c, state, seed, options);
  Found found = Search(p, state, predict, options, start);
  RefineInNullSpace(p, options, found);

  // Continuous joints: the representative nearest the seed (same pose, no 2 pi jumps).
  std::vector<double>& out = Solution(data);
  for (int i = 0; i < n; ++i) {
    double v = found.q(i);
    if (c.dofs()[i].type == model::JointType::kContinuous) {
      v = p.q_seed()(i) + DofDifference(c.dofs()[i], v, p.q_seed()(i));
      v = std::clamp(v, p.lo(i), p.hi(i));
    }
    out[i] = v;
  }
  // Bounded speed: a solution further than a frame's motion is gone to along the straight
  // line in joint space, each joint within its bound.
  bool reconfiguring = false;
  if (options.teleoperation && !options.max_step_per_dof.empty()) {
    double share = 1;
    for (int i = 0; i < n; ++i) {
      const double d = std::abs(out[i] - p.q_seed()(i)), bound = options.max_step_per_dof[i];
      if (d > bound) share = std::min(share, bound / d);
    }
    if (share < 1) {
      std::copy(out.begin(), out.end(), state.toward.begin());
      for (int i = 0; i < n; ++i) out[i] = p.q_seed()(i) + share * (out[i] - p.q_seed()(i));
      VecN q_out(n);
      for (int i = 0; i < n; ++i) q_out(i) = out[i];
      p.Evaluate(q_out, nullptr, found.eval);
      reconfiguring = true;
    }
  }
  state.reconfiguring = reconfiguring;
  if (options.teleoperation) {
    std::swap(state.before_last, state.last);
    std::copy(out.begin(), out.end(), state.last.begin());
    state.history = std::min(state.history + 1, 2);
  }
  IkResult result;
  result.status = p.Converged(found.eval) && !reconfiguring ? IkStatus::kConverged : IkStatus::kBestEffort;
  result.position_error = found.eval.position;
  result.orientation_error = found.eval.orientation;
  result.iterations = p.iterations();
  result.attempts = found.attempts;
  result.reconfiguring = reconfiguring;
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
