#include "deimos/model/topology.h"

#include <algorithm>

namespace deimos::model {

std::vector<ChainSuggestion> SuggestArmChains(const RobotModel& model, int min_dofs) {
  const int n = model.num_links();
  // moves_below[l]: some non-fixed joint (mimic included) is in the subtree below link l.
  std::vector<bool> moves_below(n, false);
  for (int l = n - 1; l >= 0; --l) {  // children come after parents
    for (int j : model.link(l).child_joints) {
      const Joint& joint = model.joint(j);
      if (joint.type != JointType::kFixed || moves_below[joint.child_link]) moves_below[l] = true;
    }
  }
  auto moving_children = [&](int l) {
    std::vector<int> out;
    for (int j : model.link(l).child_joints) {
      const Joint& joint = model.joint(j);
      if (joint.type != JointType::kFixed || moves_below[joint.child_link]) out.push_back(j);
    }
    return out;
  };
  std::vector<ChainSuggestion> out;
  std::vector<int> starts{model.root_link()};
  for (size_t s = 0; s < starts.size(); ++s) {
    const int start = starts[s];
    for (int first : moving_children(start)) {
      int joint = first;
      int dofs = 0, tip = -1;
      while (true) {
        const Joint& j = model.joint(joint);
        if (j.type != JointType::kFixed && !j.mimic) {
          ++dofs;
          tip = j.child_link;
        }
        const std::vector<int> next = moving_children(j.child_link);
        if (next.size() == 1) {
          joint = next[0];
          continue;
        }
        if (next.size() > 1) starts.push_back(j.child_link);  // a branch point: new chains start here
        break;
      }
      if (dofs < min_dofs) continue;
      // A hand's finger chains below an arm's tip are not arms of their own.
      const bool below_arm = std::any_of(out.begin(), out.end(), [&](const ChainSuggestion& arm) {
        return model.JointPath(arm.tip_link, start).has_value();
      });
      if (!below_arm) out.push_back({start, tip, dofs});
    }
  }
  return out;
}

}  // namespace deimos::model
