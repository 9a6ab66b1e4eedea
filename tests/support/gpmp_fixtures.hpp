#pragma once
// The optimizer tests' shared problem: robot1's TCP moves 2 m along x at z 1.56 past a box whose
// top the straight line passes through (start x 4.97, goal 6.97), robot2 still.

#include "cast/planning/gpmp.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <memory>

namespace cast::testing {

inline planning::GpmpProblem boxOnTheLine() {
  planning::GpmpProblem problem;
  problem.robot = barLabCollision();
  problem.start = reachingDown();
  problem.goal = problem.start;
  problem.start[0] = 3.5;
  problem.goal[0] = 5.5;
  geometry::FieldOptions field;
  field.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
  problem.field = std::make_shared<const geometry::DistanceField>(geometry::DistanceField::build(
      {{"box", placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45})}}, field));
  return problem;
}

}  // namespace cast::testing
