// The reference: KDL's ChainIkSolverPos_NR_JL as the 2020 system configured it.
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "deimos/common/random.h"
#include "deimos/kinematics/ik.h"
#include "deimos/kinematics/kdl_tree.h"

namespace deimos::kinematics {

namespace {

constexpr int kMaxIterations = 100;  // as the reference
constexpr double kEps = 1e-6;        // as the reference

// KDL's chain of a KinematicChain: one segment per moving joint (the chain's own segments,
// fixed joints already folded in), the tip offset last. Chains with mimic joints never get here.
KDL::Chain ToKdlChain(const KinematicChain& chain) {
  KDL::Chain out;
  int k = 0;
  for (const KinematicChain::Segment& s : chain.segments()) {
    const KDL::Frame F = ToKdl(s.X_prev_J);
    const KDL::Vector axis = F.M * KDL::Vector(s.axis.x(), s.axis.y(), s.axis.z());
    const auto type = s.prismatic ? KDL::Joint::TransAxis : KDL::Joint::RotAxis;
    const std::string name = chain.dofs()[s.dof].name;
    out.addSegment(KDL::Segment("segment_" + std::to_string(k++), KDL::Joint(name, F.p, axis, type), F));
  }
  out.addSegment(KDL::Segment("tip", KDL::Joint(KDL::Joint::None), ToKdl(chain.X_last_T())));
  return out;
}

class KdlIkData final : public IkData {
 public:
  explicit KdlIkData(const KinematicChain& chain)
      : IkData(chain.num_dofs()),
        kdl_chain(ToKdlChain(chain)),
        q_min(chain.num_dofs()),
        q_max(chain.num_dofs()),
        q_in(chain.num_dofs()),
        q_out(chain.num_dofs()),
        fk(kdl_chain),
        vel(kdl_chain),
        pos(kdl_chain, q_min, q_max, fk, vel, kMaxIterations, kEps) {
    for (int i = 0; i < chain.num_dofs(); ++i) {
      const ChainDof& d = chain.dofs()[i];
      // The reference narrowed continuous joints to [-pi, pi].
      q_min(i) = d.bounded ? d.lower : -std::numbers::pi;
      q_max(i) = d.bounded ? d.upper : std::numbers::pi;
    }
    pos.setJointLimits(q_min, q_max);
  }
  KDL::Chain kdl_chain;
  KDL::JntArray q_min, q_max, q_in, q_out;
  KDL::ChainFkSolverPos_recursive fk;
  KDL::ChainIkSolverVel_pinv vel;
  KDL::ChainIkSolverPos_NR_JL pos;
  SplitMix64 rng;
};

class KdlIkSolver final : public IkSolver {
 public:
  KdlIkSolver(std::shared_ptr<const KinematicChain> chain, bool restarts)
      : IkSolver(std::move(chain)), restarts_(restarts) {}
  std::string_view name() const override { return restarts_ ? "kdl-restarts" : "kdl"; }
  std::unique_ptr<IkData> MakeData() const override { return std::make_unique<KdlIkData>(chain()); }

 private:
  bool Owns(const IkData& data) const override { return dynamic_cast<const KdlIkData*>(&data) != nullptr; }

  IkResult DoSolve(IkData& base, const RigidTransform& goal, std::span<const double> seed,
                   const IkOptions& options) const override {
    auto& d = static_cast<KdlIkData&>(base);
    const int n = chain().num_dofs();
    const KDL::Frame F_goal = ToKdl(goal);
    const auto start = std::chrono::steady_clock::now();
    std::vector<double>& out = Solution(base);
    for (int i = 0; i < n; ++i) d.q_in(i) = std::clamp(seed[i], d.q_min(i), d.q_max(i));
    d.rng = SplitMix64(options.random_seed);
    IkResult result;
    double best_cost = INFINITY;
    while (true) {
      ++result.attempts;
      d.pos.CartToJnt(d.q_in, F_goal, d.q_out);
      bool finite = true;
      for (int i = 0; i < n; ++i) finite = finite && std::isfinite(d.q_out(i));
      if (finite) {
        RigidTransform X;
        chain().ForwardKinematics(std::span<const double>(d.q_out.data.data(), n), X);
        double p, r;
        PoseError(goal, X, p, r);
        const double cost = p * p + r * r;
        if (cost < best_cost) {
          best_cost = cost;
          result.position_error = p;
          result.orientation_error = r;
          for (int i = 0; i < n; ++i) out[i] = d.q_out(i);
        }
        if (p <= options.position_tolerance && r <= options.orientation_tolerance) {
          result.status = IkStatus::kConverged;
          break;
        }
        result.status = IkStatus::kBestEffort;
      }
      if (!restarts_) break;
      if (options.max_attempts > 0 && result.attempts >= options.max_attempts) break;
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= options.time_budget) break;
      for (int i = 0; i < n; ++i) d.q_in(i) = d.rng.Uniform(d.q_min(i), d.q_max(i));  // a random restart
    }
    if (result.status == IkStatus::kFailed) {
      for (int i = 0; i < n; ++i) out[i] = std::clamp(seed[i], d.q_min(i), d.q_max(i));
    }
    result.iterations = result.attempts * kMaxIterations;  // KDL does not report its count
    return result;
  }

  bool restarts_;
};

}  // namespace

std::unique_ptr<IkSolver> MakeKdlIkSolver(std::shared_ptr<const KinematicChain> chain, bool restarts) {
  return std::make_unique<KdlIkSolver>(std::move(chain), restarts);
}

}  // namespace deimos::kinematics
