#pragma once
// bar_lab planning workspaces around test objects.

#include "cast/planning/workspace.hpp"
#include "support/collision_fixture.hpp"

#include <string>
#include <utility>
#include <vector>

namespace cast::testing {

/// A bar_lab workspace of world-frame test objects, with a field over `region`.
inline planning::Workspace barLabWorkspace(
    const std::vector<std::pair<std::string, geometry::TriangleMesh>>& objects,
    const Eigen::AlignedBox3d& region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0),
                                                            Eigen::Vector3d(10, 7, 3))) {
  std::vector<planning::WorkspaceObject> input;
  for (const auto& [id, mesh] : objects) input.push_back({id, mesh, Eigen::Isometry3d::Identity()});
  planning::WorkspaceOptions options;
  options.field.region = region;
  return planning::Workspace(barLab(), barLabSpheres(), barLabPairs(), std::move(input), options);
}

}  // namespace cast::testing
