// deimos bench model: URDF load and whole-tree forward kinematics beside KDL.
#include <kdl/treefksolverpos_recursive.hpp>

#include <iomanip>
#include <iostream>
#include <numbers>
#include <random>

#include "bench_common.h"
#include "deimos/common/test_robots.h"
#include "deimos/kinematics/forward_kinematics.h"
#include "deimos/kinematics/kdl_tree.h"
#include "deimos/model/resource_resolver.h"
#include "deimos/model/urdf_loader.h"

namespace deimos::app {

namespace fs = std::filesystem;

namespace {

// Random configurations within limits; continuous joints over [-2 pi, 2 pi].
std::vector<std::vector<double>> RandomConfigurations(const model::RobotModel& robot, int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::vector<double>> out(count, std::vector<double>(robot.num_dofs()));
  for (auto& q : out) {
    for (int i = 0; i < robot.num_dofs(); ++i) {
      const model::Dof& d = robot.dofs()[i];
      const double lo = d.bounded ? d.lower : -2 * std::numbers::pi, hi = d.bounded ? d.upper : 2 * std::numbers::pi;
      q[i] = std::uniform_real_distribution<double>(lo, std::max(lo, hi))(rng);
    }
  }
  return out;
}

}  // namespace

int BenchModel(const BenchArgs& args, const fs::path& shared) {
  const int loads = args.repeat > 0 ? args.repeat : 20;
  const int configs = 2000;
  if (!args.json) {
    std::cout << "deimos bench model: URDF load (median of " << loads << ") and whole-tree forward kinematics\n"
              << "(mean per configuration over " << configs
              << " random configurations; KDL = TreeFkSolverPos_recursive for every link,\n"
                 "the reference's way to get all link poses; KDL walk = every Segment::pose(q) composed\n"
                 "once, parents first, the fastest way through KDL's API)\n\n"
              << std::left << std::setw(12) << "robot" << std::right << std::setw(7) << "links" << std::setw(6)
              << "dofs" << std::setw(11) << "load ms" << std::setw(14) << "deimos fk us" << std::setw(12)
              << "kdl fk us" << std::setw(12) << "kdl/deimos" << std::setw(14) << "kdl walk us" << std::setw(12)
              << "walk/deimos" << "\n";
  }
  int failures = 0;
  for (const testing::SharedRobot& r : testing::kSharedRobots) {
    const fs::path path = shared / r.path;
    model::UrdfLoadOptions options;
    options.package_path = model::PackageSearchPath(std::vector<fs::path>{shared / "robots", shared / "worlds"});
    std::vector<double> load_s;
    std::shared_ptr<const model::RobotModel> robot;
    for (int i = 0; i < loads; ++i) {
      Diagnostics d;
      const auto t0 = BenchClock::now();
      auto result = model::LoadUrdfFile(path, options, d);
      load_s.push_back(Seconds(BenchClock::now() - t0));
      if (!result.ok()) {
        std::cerr << "deimos bench model: " << r.name << " did not load:\n" << d.Format();
        robot.reset();
        break;
      }
      robot = *result;
    }
    if (!robot) {
      ++failures;
      continue;
    }
    const auto qs = RandomConfigurations(*robot, configs, 7);
    kinematics::KinematicsData data(*robot);
    double sink = 0;
    int rounds = 0;
    const auto t0 = BenchClock::now();
    do {
      for (const auto& q : qs) {
        kinematics::ForwardKinematics(*robot, data, q);
        sink += data.X_WL(robot->num_links() - 1).translation().x();
      }
      ++rounds;
    } while (Seconds(BenchClock::now() - t0) < 0.2);
    const double ours_us = Seconds(BenchClock::now() - t0) / (rounds * configs) * 1e6;

    auto tree = kinematics::ToKdlTree(*robot);
    KDL::TreeFkSolverPos_recursive solver(*tree);
    std::vector<KDL::JntArray> kdl_q;
    for (const auto& q : qs) {
      kinematics::ForwardKinematics(*robot, data, q);
      KDL::JntArray a(tree->getNrOfJoints());
      for (const auto& [name, element] : tree->getSegments()) {
        const auto joint = robot->FindJoint(GetTreeElementSegment(element).getJoint().getName());
        if (joint && GetTreeElementSegment(element).getJoint().getType() != KDL::Joint::None) {
          a(GetTreeElementQNr(element)) = data.joint_positions()[*joint];
        }
      }
      kdl_q.push_back(a);
    }
    KDL::Frame frame;
    rounds = 0;
    const auto t1 = BenchClock::now();
    do {
      for (const auto& a : kdl_q) {
        for (const model::Link& link : robot->links()) {
          solver.JntToCart(a, frame, link.name);
          sink += frame.p.x();
        }
      }
      ++rounds;
    } while (Seconds(BenchClock::now() - t1) < 0.2);
    const double kdl_us = Seconds(BenchClock::now() - t1) / (rounds * configs) * 1e6;

    // The best one can do with KDL's API: each segment's pose(q) composed once, parents first.
    std::vector<const KDL::Segment*> segment(robot->num_joints());
    std::vector<int> q_nr(robot->num_joints(), -1);
    for (int j = 0; j < robot->num_joints(); ++j) {
      const auto& element = tree->getSegments().at(robot->link(robot->joint(j).child_link).name);
      segment[j] = &GetTreeElementSegment(element);
      if (segment[j]->getJoint().getType() != KDL::Joint::None) q_nr[j] = GetTreeElementQNr(element);
    }
    std::vector<KDL::Frame> F_W(robot->num_links());
    rounds = 0;
    const auto t2 = BenchClock::now();
    do {
      for (const auto& a : kdl_q) {
        for (int j = 0; j < robot->num_joints(); ++j) {
          const model::Joint& joint = robot->joint(j);
          F_W[joint.child_link] = F_W[joint.parent_link] * segment[j]->pose(q_nr[j] >= 0 ? a(q_nr[j]) : 0.0);
        }
        sink += F_W.back().p.x();
      }
      ++rounds;
    } while (Seconds(BenchClock::now() - t2) < 0.2);
    const double walk_us = Seconds(BenchClock::now() - t2) / (rounds * configs) * 1e6;
    const double load_ms = Quantile(load_s, 0.5) * 1e3;
    if (args.json) {
      Json j{{"area", "model"},       {"robot", r.name},          {"links", robot->num_links()},
             {"dofs", robot->num_dofs()}, {"load_ms", load_ms},     {"fk_us", ours_us},
             {"kdl_fk_us", kdl_us},   {"kdl_over_deimos", kdl_us / ours_us},
             {"kdl_walk_us", walk_us}, {"kdl_walk_over_deimos", walk_us / ours_us}};
      std::cout << j.dump() << "\n";
    } else {
      std::cout << std::left << std::setw(12) << r.name << std::right << std::setw(7) << robot->num_links()
                << std::setw(6) << robot->num_dofs() << std::fixed << std::setprecision(2) << std::setw(11)
                << load_ms << std::setw(14) << ours_us << std::setw(12) << kdl_us << std::setw(11)
                << std::setprecision(1) << kdl_us / ours_us << "x" << std::setprecision(2) << std::setw(14)
                << walk_us << std::setw(12) << std::setprecision(1) << walk_us / ours_us << "x"
                << std::defaultfloat << "\n";
    }
    if (sink == 12345.678) std::cout << "";  // keep the loops observable
  }
  return failures ? 1 : 0;
}


}  // namespace deimos::app
