#pragma once
// Link-tree helpers shared by the cable module's simulations (internal).

#include "cast/robot/robot_model.hpp"

namespace cast::cable {

/// Whether `link` is `ancestor` or hangs below it in the link tree.
inline bool atOrBelow(const robot::RobotModel& model, int link, int ancestor) {
  while (link >= 0) {
    if (link == ancestor) return true;
    const int joint = model.links()[link].parent_joint;
    link = joint < 0 ? -1 : model.joints()[joint].parent_link;
  }
  return false;
}

}  // namespace cast::cable
