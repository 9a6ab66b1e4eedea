#pragma once
// Rest shapes of one cable housing of a robot (robot::Cable) by the XPBD rod (xpbd_rod.hpp), in
// the cable's prediction frame, as the learned model sees them.
//
// The shape in the prediction frame F depends on the cable's inputs only: F is the first arm
// link (link_1, turned by joint 1 about the vertical), so gravity is the same in F whatever the
// gantry and joint 1 do, and the obstacles are the spheres of F and of every link below it (the
// arm from link_1 on with its tool). Links above F (column, cart) move relative to F with joint 1
// and are not obstacles of the simulation: the housing hangs from link_3 below them.
// Other joints sit at their reference value (0 clamped to the limits); the result does not
// depend on them.
//
// Thread-safety: a CableSimulator is immutable; every call takes the caller's workspace.

#include "cast/cable/xpbd_rod.hpp"
#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <Eigen/Core>

#include <memory>
#include <utility>
#include <vector>

namespace cast::cable {

/// Where the housing starts before it relaxes: an arch bowed along gravity ("down", falling onto
/// what is below) or against it ("up", a stiff hose can stay standing), each leaning a tenth
/// towards (down) or away from (up) the side of attachment A's bracket, so that a vertical chord
/// still gets two opposite starts. Where the two rest apart, the housing has two rest shapes.
enum class StartBow { kDown, kUp };
const char* startBowName(StartBow start);

/// One relaxed housing.
struct CableRest {
  Eigen::Matrix3Xd chain_F;  ///< 3 x particles in the prediction frame, attachment A first
  RodRest rod;               ///< the simulation's own figures (points in the world)
  /// A particle lies inside one of the arm's spheres (one that holds neither attachment): the
  /// housing is trapped in the arm, not a rest shape a real hose takes.
  bool inside_arm = false;
};

class CableSimulator {
 public:
  /// `pairs` are the model's self-collision pairs (robot/self_collision_pairs.hpp); only those
  /// with both links at or below the prediction frame are used.
  /// @throws std::invalid_argument for a cable index out of range.
  CableSimulator(std::shared_ptr<const robot::RobotModel> model, const robot::RobotSpheres& spheres,
                 std::vector<std::pair<int, int>> pairs, int cable, XpbdSettings settings = {});

  const robot::RobotModel& model() const { return *model_; }
  const robot::Cable& cable() const { return model_->cables()[cable_]; }
  const XpbdSettings& settings() const { return settings_; }
  RodParameters rod() const;

  /// The stacked configuration for these input values (in the cable's input order).
  /// @throws std::invalid_argument when inputs has the wrong size.
  Eigen::VectorXd configuration(const Eigen::VectorXd& inputs) const;

  /// Whether two of the arm's own spheres of a checked pair overlap.
  bool selfColliding(const Eigen::VectorXd& inputs, robot::KinematicsWorkspace& ws) const;

  /// Whether an attachment (a bracket) lies inside a sphere of another link than its own, as a
  /// folded elbow can put the forearm's bracket into the upper arm.
  bool attachmentInsideArm(const Eigen::VectorXd& inputs, robot::KinematicsWorkspace& ws) const;

  /// The relaxed housing for these input values.
  /// @throws RodError when the attachments are further apart than the rest length.
  CableRest rest(const Eigen::VectorXd& inputs, robot::KinematicsWorkspace& ws,
                 StartBow start) const;

 private:
  std::shared_ptr<const robot::RobotModel> model_;
  int cable_ = -1;
  XpbdSettings settings_;
  std::vector<robot::LinkSphere> obstacles_;       // the arm's spheres, link frames
  std::vector<std::pair<int, int>> sphere_pairs_;  // indices into obstacles_
};

}  // namespace cast::cable
