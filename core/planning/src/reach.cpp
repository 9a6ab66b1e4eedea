#include "reach.hpp"

#include <algorithm>
#include <utility>

namespace cast::planning::internal {

std::vector<double> reachAlongTree(const robot::RobotModel& model,
                                   const std::vector<double>& link_extent) {
  std::vector<double> reach(static_cast<std::size_t>(model.dof()), 1.0);
  for (int q = 0; q < model.dof(); ++q) {
    const robot::Joint& joint = model.actuatedJoint(q);
    if (joint.type == robot::JointType::kPrismatic) continue;
    double farthest = 0.0;
    std::vector<std::pair<int, double>> stack{{joint.child_link, 0.0}};
    while (!stack.empty()) {
      const auto [link, travelled] = stack.back();
      stack.pop_back();
      farthest = std::max(farthest, travelled + link_extent[static_cast<std::size_t>(link)]);
      for (const robot::Joint& child : model.joints()) {
        if (child.parent_link == link) {
          stack.emplace_back(child.child_link, travelled + child.X_PJ.translation().norm());
        }
      }
    }
    reach[static_cast<std::size_t>(q)] = farthest;
  }
  return reach;
}

}  // namespace cast::planning::internal
