#pragma once
// How far the robot's bodies can move along a straight joint-space motion q(s) = q_a + s delta,
// s in [0, 1]: the bound that spaces collision checks (the RRT seed's conservative advancement,
// the certificate's skipping of far pairs, the optimizer's interpolation density).
//
// The bound (Schwarzer, Saha & Latombe 2005, "Adaptive dynamic collision checking for single and
// multiple articulated robots in complex environments", eq. 3): a point p of link L moves with
// dp/ds = sum_j delta_j a_j x (p - o_j) over L's revolute supporting joints j (axis a_j through
// o_j, the joint's frame origin) plus delta_j a_j over its prismatic ones, so its whole
// displacement is at most
//     sum_j |delta_j| r_j(L),   r_j(L) = 1 (prismatic), or a bound on |p - o_j| (revolute).
// For a revolute joint r_j(L) is the length of the joint offsets from o_j down the tree to L's
// origin plus L's extent (its bodies' farthest point from that origin): by the triangle
// inequality no configuration puts a point of L farther from o_j.
//
// Two bodies on links A and B: their distance changes by at most their relative motion, and the
// joints that support both move them together (as one rigid body), so only the joints that
// support one but not the other count: sum over supp(A) \ supp(B) of |delta_j| r_j(A) plus the
// same for B. For two links of one arm that is the wrist's own joints, not the gantry's.
//
// Immutable after construction; safe to share between threads.

#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <span>
#include <vector>

namespace cast::robot {

class MotionBounds {
 public:
  /// `link_extent` holds one value per link (RobotModel::links() order): the farthest point of
  /// the bodies on that link from the link's origin (m, >= 0; 0 for a link without bodies).
  /// @throws std::invalid_argument for a wrong count or a negative or non-finite extent.
  MotionBounds(const RobotModel& model, std::span<const double> link_extent);

  /// One supporting joint's share of a link's bound: |delta_q| * reach (m per m or rad).
  struct Term {
    int q = -1;  ///< the stacked index whose rate moves it
    double reach = 0.0;
    int slot = -1;  ///< the joint's motion slot (Joint::motion_slot; a mimic's own)
  };
  /// The terms of `link`, one per supporting joint, by motion slot.
  std::span<const Term> terms(int link) const { return terms_[static_cast<std::size_t>(link)]; }

  /// Largest displacement (m) of any point of `link`'s bodies along q_a -> q_a + delta.
  /// @pre delta has dof() entries.
  double link(int link, const Eigen::Ref<const Eigen::VectorXd>& delta) const;
  /// Largest change (m) of the distance between a body on `link_a` and one on `link_b` along
  /// q_a -> q_a + delta (their relative motion). @pre delta has dof() entries.
  double pair(int link_a, int link_b, const Eigen::Ref<const Eigen::VectorXd>& delta) const;
  /// The terms of that relative motion: the joints that support one of the links but not both,
  /// by stacked index (pair(a, b, delta) = sum |delta_q| reach over them).
  std::vector<Term> pairTerms(int link_a, int link_b) const;

 private:
  std::vector<std::vector<Term>> terms_;  // per link, sorted by q
};

}  // namespace cast::robot
