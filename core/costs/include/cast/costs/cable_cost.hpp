#pragma once
// The cable factor: the seed paper's cable curve as a hinge cost. For each learned cable
// (robot::Cable::Model::kCurve, its cable::CableModel) and each of its branches b, the curve
//   x_b(s) = (1 - s) p_A(q) + s p_B(q) + R_WF(q) sum_j w_j(s) rho_bj(u(q))
// (chebyshev.hpp: p_A, p_B the attachments in the world by FK, R_WF the rotation of the
// prediction frame link F in the world, rho_bj the branch's interior nodal residuals in F,
// w_j the barycentric Chebyshev weights, u the cable's input joints) is sampled at M interior
// points s_k = k / (M + 1), k = 1..M, and each point x is a hinge
//  - on the distance field, as the obstacle cost: max(0, radius + epsilon - d(x)), d less the
//    field's interpolation bound, when the cable's arm moves (a still cable's distance to the
//    static scene cannot change);
//  - on the spheres of the other arms' links (links not turned by a joint of the cable's group,
//    turned by some joint; bridges, which meet only named links, left out):
//    max(0, r_sphere + radius + epsilon_self - |x - c|), for links of which one moves.
// The cable is not checked against its own arm's spheres: it is pinned to them and rests on
// them by design (the simulation's contacts keep it outside them).
// Each sample point is one residual row, e = sqrt(sum of its hinges^2) (as collision_costs.hpp
// groups a link's spheres), rows ordered cable by cable, branch by branch, point by point.
//
// Jacobian (analytic, through the network):
//   dx/dq = (1 - s) J_A + s J_B + [omega_F columns] x (R v) + R (sum_j w_j d rho_j / d u) du/dq,
// v = sum_j w_j rho_j, J_A and J_B the attachments' point Jacobians, omega_F the angular rows of
// F's frame Jacobian (kinematics.hpp), d rho / d u from CableModel::residuals; a field hinge h
// adds -h grad d . dx/dq, a sphere hinge -h u . (dx/dq - dc/dq) (u the unit vector from c to x).
//
// Zero region: a sample point moves by at most sum_j a_j |dq_j| with
//   a_j = max(r_A,j, r_B,j) + |v|max [j revolute, turns F] + Lambda L scale_j [j an input]
// (r the attachments' motion bounds, robot::MotionBounds; |R'v' - Rv| <= |v' - v| + angle |v|;
// Lambda = max_k sum_j |w_j(s_k)|; L the branch network's Lipschitz bound,
// CableModel::lipschitzBound; scale_j the input scaling 2 / (upper - lower)), an other arm's
// sphere by its link's motion bound; with free the smallest slack of any point (field free
// radius, sphere gaps), half of it for each side: w_j = 2 a_j / free.
//
// Envelopes (robot::Cable::Model::kEnvelope, cable::CableModels::envelopes) get no rows: the
// tool loops are certified and reported (certification.hpp), not optimized (docs/cable.md,
// "The cable factor"); CableCost reads only the learned curves of `cables`.
//
// Thread-safety: immutable; evaluation uses the evaluating thread's CostWorkspace (its cable
// scratch, CostWorkspace::cable; made with the workspace by workspaceFactory(model, cables)).

#include "cast/cable/cable_models.hpp"
#include "cast/cable/mlp.hpp"
#include "cast/costs/collision_model.hpp"
#include "cast/costs/configuration_cost.hpp"
#include "cast/geometry/distance_field.hpp"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace cast::costs {

/// Per-thread working memory of CableCost (inside a CostWorkspace), sized at construction: the
/// networks' workspaces are warmed up there, so no evaluation allocates.
class CableScratch {
 public:
  CableScratch(const robot::RobotModel& robot, std::shared_ptr<const cable::CableModels> cables);
  const std::shared_ptr<const cable::CableModels>& cables() const { return cables_; }

 private:
  friend class CableCost;
  struct PerCable {
    cable::MlpWorkspace mlp;
    Eigen::VectorXd inputs;  // the cable's input joint values
    Eigen::VectorXd rho;     // 3 (N - 2)
    Eigen::MatrixXd drho;    // 3 (N - 2) x inputs
    int drho_branch = -1;    // the branch drho is of in this evaluation (-1: none)
  };
  std::shared_ptr<const cable::CableModels> cables_;
  std::vector<PerCable> per_cable_;  // per RobotModel::cables() entry (empty for none)
  Eigen::Matrix3Xd J_A, J_B, J_x;    // 3 x dof
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_F;
};

class CableCost final : public ConfigurationCost {
 public:
  /// The sample points per branch: 10, as the basis' N = 10 nodes (docs/cable.md, "The cable
  /// factor"): 5.3 cm of arc apart on the 0.58 m forearm run, closer than the 0.04 m housing's
  /// diameter, so the points' balls overlap along the curve and the margins cover the rest.
  static constexpr int kSamples = 10;

  /// `cables` in RobotModel::cables() order (nullptr entries have no learned curve); `epsilon`
  /// the field margin, `epsilon_self` the margin to the other arms' spheres.
  /// @throws std::invalid_argument for null arguments, a model that does not fit its cable
  ///   (input count), cables of another robot (count), samples < 1 or a negative margin.
  CableCost(std::shared_ptr<const RobotCollisionModel> model,
            std::shared_ptr<const geometry::DistanceField> field,
            std::shared_ptr<const cable::CableModels> cables, double epsilon, double epsilon_self,
            int samples = kSamples);

  double epsilon() const { return epsilon_; }
  double epsilonSelf() const { return epsilon_self_; }
  int samples() const { return samples_; }
  const std::shared_ptr<const cable::CableModels>& cables() const { return cables_; }
  int dim() const override { return rows_; }
  int dof() const override { return model_->robot().dof(); }
  void evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* J,
                graph::Workspace* workspace) const override;
  bool zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                  Eigen::Ref<Eigen::VectorXd> weights) const override;

  /// The smallest clearance of the checked cable points at q (m): the field's distance less its
  /// interpolation bound and the radius, and |x - c| - r_sphere - radius to the other arms'
  /// spheres, over what this cost checks; +infinity when it checks nothing. For the margins
  /// near a close start or goal.
  double clearance(const Eigen::Ref<const Eigen::VectorXd>& q) const;

 private:
  struct Curve {
    int index = -1;  // in RobotModel::cables()
    double tube = 0.0;  // hose radius plus the model's validated p99 error (as the certificate)
    bool field = false;
    std::vector<int> columns;       // stacked joints the curve depends on, sorted
    std::vector<int> other_links;   // the other arms' links checked against it
    Eigen::MatrixXd w;              // samples x (N - 2): interior weights at the samples
    double lambda = 0.0;            // max_k sum_j |w_kj|
    Eigen::VectorXd attach_reach;   // per joint (dof): max(r_A,j, r_B,j)
    Eigen::VectorXd rotation;       // per joint: 1 for a revolute joint that turns F
    Eigen::VectorXd network_reach;  // per joint: Lambda L scale_j (the largest over branches)
    Eigen::VectorXd other_reach;    // per joint: the largest motion term of the other links
  };
  // The links of other arms than `group`'s that a cable is checked against (see the file
  // comment); `field` whether it meets the field.
  std::vector<int> otherLinks(const std::string& group, const std::string& cable,
                              bool field) const;
  // Calls visit(curve, cable, per-cable scratch, branch, k, x, v, R_WF) for every sample point k
  // of every branch, in row order, at the kinematics in `kin`; x the point in the world,
  // v = sum_j w_j rho_j in F; the scratch holds the branch's rho (no Jacobians) during the visit.
  template <typename Visit>
  void forEachPoint(const CostWorkspace::Kinematics& kin, CableScratch& scratch,
                    const Eigen::Ref<const Eigen::VectorXd>& q, Visit&& visit) const;

  std::shared_ptr<const RobotCollisionModel> model_;
  std::shared_ptr<const geometry::DistanceField> field_;
  std::shared_ptr<const cable::CableModels> cables_;
  double epsilon_;
  double epsilon_self_;
  int samples_;
  int rows_ = 0;
  std::vector<Curve> curves_;
  Eigen::VectorXd s_;  // the samples' arc fractions
};

}  // namespace cast::costs
