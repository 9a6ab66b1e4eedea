#include "cast/costs/cable_cost.hpp"

#include "cast/cable/cable_model.hpp"
#include "hinge_rows.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace cast::costs {

using internal::finishRow;

CableScratch::CableScratch(const robot::RobotModel& robot,
                           std::shared_ptr<const cable::CableModels> cables)
    : cables_(std::move(cables)),
      J_A(3, robot.dof()),
      J_B(3, robot.dof()),
      J_x(3, robot.dof()),
      J_F(6, robot.dof()) {
  if (!cables_) return;
  per_cable_.resize(cables_->curves.size());
  for (std::size_t i = 0; i < cables_->curves.size(); ++i) {
    const cable::CableModel* model = cables_->curves[i].get();
    if (model == nullptr) continue;
    PerCable& per = per_cable_[i];
    const auto inputs = static_cast<Eigen::Index>(model->inputNames().size());
    const Eigen::Index outputs = 3 * model->basis().interiorNodes();
    per.inputs = 0.5 * (model->inputLower() + model->inputUpper());
    per.rho.resize(outputs);
    per.drho.resize(outputs, inputs);
    // Sizes the network's workspace (its branches share their hidden layers).
    model->residuals(0, per.inputs, per.rho, &per.drho, per.mlp);
  }
}

CableCost::CableCost(std::shared_ptr<const RobotCollisionModel> model,
                     std::shared_ptr<const geometry::DistanceField> field,
                     std::shared_ptr<const cable::CableModels> cables, double epsilon,
                     double epsilon_self, int samples)
    : model_(std::move(model)),
      field_(std::move(field)),
      cables_(std::move(cables)),
      epsilon_(epsilon),
      epsilon_self_(epsilon_self),
      samples_(samples) {
  if (!model_ || !field_ || !cables_) {
    throw std::invalid_argument("CableCost: needs a collision model, a field and cable models");
  }
  if (samples_ < 1) {
    throw std::invalid_argument("CableCost: samples must be at least 1, got " +
                                std::to_string(samples_));
  }
  if (!(epsilon_ >= 0.0) || !(epsilon_self_ >= 0.0)) {
    throw std::invalid_argument("CableCost: margins must be >= 0");
  }
  const robot::RobotModel& robot = model_->robot();
  const int dof = robot.dof();
  if (cables_->curves.size() != robot.cables().size() ||
      (!cables_->envelopes.empty() && cables_->envelopes.size() != robot.cables().size())) {
    throw std::invalid_argument("CableCost: " + std::to_string(cables_->curves.size()) +
                                " cable models and " + std::to_string(cables_->envelopes.size()) +
                                " envelopes for a robot with " +
                                std::to_string(robot.cables().size()) + " cables");
  }
  s_.resize(samples_);
  for (int k = 0; k < samples_; ++k) s_[k] = (k + 1.0) / (samples_ + 1.0);

  // The attachments' motion bounds: each attachment link's extent reaches its attachment.
  std::vector<double> extent(robot.links().size(), 0.0);
  for (const robot::Cable& c : robot.cables()) {
    extent[static_cast<std::size_t>(c.link_a)] =
        std::max(extent[static_cast<std::size_t>(c.link_a)], c.p_a.norm());
    extent[static_cast<std::size_t>(c.link_b)] =
        std::max(extent[static_cast<std::size_t>(c.link_b)], c.p_b.norm());
  }
  const robot::MotionBounds attachments(robot, extent);

  for (std::size_t i = 0; i < cables_->curves.size(); ++i) {
    const cable::CableModel* m = cables_->curves[i].get();
    if (m == nullptr) continue;
    const robot::Cable& c = robot.cables()[i];
    if (m->inputNames().size() != c.inputs.size()) {
      throw std::invalid_argument("CableCost: the model of cable '" + c.name + "' takes " +
                                  std::to_string(m->inputNames().size()) + " inputs, the cable " +
                                  std::to_string(c.inputs.size()));
    }
    Curve curve;
    curve.index = static_cast<int>(i);
    // The tube the certificate checks: the hose and the model's validated p99 error.
    curve.tube = c.radius_m + m->figures().test_p99_m;
    curve.field =
        model_->moving(c.link_a) || model_->moving(c.link_b) || model_->moving(c.frame_link);
    for (int link : {c.link_a, c.link_b, c.frame_link}) {
      for (int q : robot.supportingJoints(link)) curve.columns.push_back(q);
    }
    for (int q : c.inputs) curve.columns.push_back(q);
    std::sort(curve.columns.begin(), curve.columns.end());
    curve.columns.erase(std::unique(curve.columns.begin(), curve.columns.end()),
                        curve.columns.end());

    curve.other_links = otherLinks(c.group, c.name, curve.field);

    const cable::ChebyshevBasis& basis = m->basis();
    curve.w.resize(samples_, basis.interiorNodes());
    Eigen::VectorXd row(basis.interiorNodes());
    for (int k = 0; k < samples_; ++k) {
      basis.interiorWeights(s_[k], row);
      curve.w.row(k) = row.transpose();
      curve.lambda = std::max(curve.lambda, row.cwiseAbs().sum());
    }

    curve.attach_reach = Eigen::VectorXd::Zero(dof);
    for (int link : {c.link_a, c.link_b}) {
      for (const robot::MotionBounds::Term& t : attachments.terms(link)) {
        curve.attach_reach[t.q] = std::max(curve.attach_reach[t.q], t.reach);
      }
    }
    curve.rotation = Eigen::VectorXd::Zero(dof);
    for (int q : robot.supportingJoints(c.frame_link)) {
      if (robot.actuatedJoint(q).type != robot::JointType::kPrismatic) curve.rotation[q] = 1.0;
    }
    curve.network_reach = Eigen::VectorXd::Zero(dof);
    for (int b = 0; b < m->branches(); ++b) {
      for (std::size_t k = 0; k < c.inputs.size(); ++k) {
        const auto e = static_cast<Eigen::Index>(k);
        const double scale = 2.0 / (m->inputUpper()[e] - m->inputLower()[e]);
        double& reach = curve.network_reach[c.inputs[k]];
        reach = std::max(reach, curve.lambda * m->lipschitzBound(b) * scale);
      }
    }
    curve.other_reach = Eigen::VectorXd::Zero(dof);
    for (int link : curve.other_links) {
      for (const robot::MotionBounds::Term& t : model_->motionBounds().terms(link)) {
        curve.other_reach[t.q] = std::max(curve.other_reach[t.q], t.reach);
      }
    }
    rows_ += m->branches() * samples_;
    curves_.push_back(std::move(curve));
  }
}

std::vector<int> CableCost::otherLinks(const std::string& group_name, const std::string& cable,
                                       bool field) const {
  const robot::RobotModel& robot = model_->robot();
  // The other arms' links: turned by some joint, by none of the cable's group.
  const robot::Group* group = robot.findGroup(group_name);
  if (group == nullptr) {
    throw std::invalid_argument("CableCost: cable '" + cable + "' names no group of the robot");
  }
  std::vector<int> out;
  for (int link = 0; link < static_cast<int>(robot.links().size()); ++link) {
    const auto support = robot.supportingJoints(link);
    const bool own = std::any_of(support.begin(), support.end(), [&](int q) {
      return std::find(group->q_indices.begin(), group->q_indices.end(), q) !=
             group->q_indices.end();
    });
    if (support.empty() || own || !robot.links()[link].meetsScene() ||
        model_->linkSpheres(link).count == 0) {
      continue;
    }
    if (field || model_->moving(link)) out.push_back(link);
  }
  return out;
}

template <typename Visit>
void CableCost::forEachPoint(const CostWorkspace::Kinematics& kin, CableScratch& scratch,
                             const Eigen::Ref<const Eigen::VectorXd>& q, Visit&& visit) const {
  const robot::RobotModel& robot = model_->robot();
  for (const Curve& curve : curves_) {
    const robot::Cable& c = robot.cables()[static_cast<std::size_t>(curve.index)];
    const cable::CableModel& m = *cables_->curves[static_cast<std::size_t>(curve.index)];
    CableScratch::PerCable& per = scratch.per_cable_[static_cast<std::size_t>(curve.index)];
    const Eigen::Vector3d p_A = kin.ws.X_WL(c.link_a) * c.p_a;
    const Eigen::Vector3d p_B = kin.ws.X_WL(c.link_b) * c.p_b;
    const Eigen::Matrix3d R_WF = kin.ws.X_WL(c.frame_link).linear();
    for (std::size_t k = 0; k < c.inputs.size(); ++k) {
      per.inputs[static_cast<Eigen::Index>(k)] = q[c.inputs[k]];
    }
    for (int b = 0; b < m.branches(); ++b) {
      m.residuals(b, per.inputs, per.rho, nullptr, per.mlp);
      for (int k = 0; k < samples_; ++k) {
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        for (Eigen::Index j = 0; j < curve.w.cols(); ++j) {
          v += curve.w(k, j) * per.rho.segment<3>(3 * j);
        }
        const double s = s_[k];
        const Eigen::Vector3d x = (1.0 - s) * p_A + s * p_B + R_WF * v;
        visit(curve, c, per, b, k, x, v, R_WF);
      }
    }
  }
}

void CableCost::evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e,
                         graph::BlockRef* J, graph::Workspace* workspace) const {
  std::unique_ptr<CostWorkspace> local;
  CostWorkspace& costs = CostWorkspace::of(workspace, model_, local);
  const CostWorkspace::Kinematics& kin = costs.at(*model_, q, J != nullptr);
  CableScratch& scratch = costs.cable(cables_);
  const robot::RobotModel& robot = model_->robot();
  const robot::PointSet& points = model_->points();
  const double bound = field_->interpolationBound();
  if (J != nullptr) J->setZero();
  Eigen::Index row = 0;
  Eigen::Vector3d gradient;
  // The attachments' and the frame's Jacobians (per curve) and the network's (per branch) only
  // where a hinge is active: most points of most evaluations are clear.
  int frame_jacobians = -1;  // the curve whose J_A, J_B, J_F the scratch holds
  for (CableScratch::PerCable& per : scratch.per_cable_) per.drho_branch = -1;
  forEachPoint(
      kin, scratch, q,
      [&](const Curve& curve, const robot::Cable& c, CableScratch::PerCable& per, int b, int k,
          const Eigen::Vector3d& x, const Eigen::Vector3d& v, const Eigen::Matrix3d& R_WF) {
        // dx/dq over the curve's columns, when a hinge of this point needs it.
        bool have_jacobian = false;
        auto dx = [&]() -> const Eigen::Matrix3Xd& {
          if (have_jacobian) return scratch.J_x;
          if (frame_jacobians != curve.index) {
            robot::pointJacobian(robot, kin.ws, c.link_a, c.p_a, scratch.J_A);
            robot::pointJacobian(robot, kin.ws, c.link_b, c.p_b, scratch.J_B);
            robot::frameJacobian(robot, kin.ws, c.frame_link, scratch.J_F);
            frame_jacobians = curve.index;
          }
          if (per.drho_branch != b) {  // the same rho, now with d rho / d u
            cables_->curves[static_cast<std::size_t>(curve.index)]->residuals(
                b, per.inputs, per.rho, &per.drho, per.mlp);
            per.drho_branch = b;
          }
          const double s = s_[k];
          const Eigen::Vector3d Rv = R_WF * v;
          for (int col : curve.columns) {
            scratch.J_x.col(col) = (1.0 - s) * scratch.J_A.col(col) + s * scratch.J_B.col(col) +
                                   scratch.J_F.col(col).head<3>().cross(Rv);
          }
          for (std::size_t i = 0; i < c.inputs.size(); ++i) {
            Eigen::Vector3d dv = Eigen::Vector3d::Zero();
            for (Eigen::Index j = 0; j < curve.w.cols(); ++j) {
              dv += curve.w(k, j) * per.drho.block<3, 1>(3 * j, static_cast<Eigen::Index>(i));
            }
            scratch.J_x.col(c.inputs[i]) += R_WF * dv;
          }
          have_jacobian = true;
          return scratch.J_x;
        };
        double sum_squares = 0.0;
        if (curve.field) {
          const double d = field_->distance(x, J != nullptr ? &gradient : nullptr) - bound;
          const double hinge = curve.tube + epsilon_ - d;
          if (hinge > 0.0) {
            sum_squares += hinge * hinge;
            if (J != nullptr) {
              const Eigen::Matrix3Xd& J_x = dx();
              for (int col : curve.columns) {
                (*J)(row, col) -= hinge * gradient.dot(J_x.col(col));
              }
            }
          }
        }
        for (int link : curve.other_links) {
          const Eigen::Vector3d centre = kin.ws.X_WL(link) * model_->boundCenter(link);
          if ((x - centre).norm() >= model_->boundRadius(link) + curve.tube + epsilon_self_) {
            continue;  // broad phase: no sphere of the link is within the margin
          }
          const RobotCollisionModel::LinkSpheres& spheres = model_->linkSpheres(link);
          for (int t = spheres.first; t < spheres.first + spheres.count; ++t) {
            const Eigen::Vector3d delta = x - kin.points.p_WQ.col(t);
            const double distance = delta.norm();
            const double hinge = model_->radius(t) + curve.tube + epsilon_self_ - distance;
            if (hinge <= 0.0) continue;
            sum_squares += hinge * hinge;
            if (J == nullptr || distance <= 0.0) continue;  // no direction
            const Eigen::Vector3d u = delta / distance;
            const Eigen::Matrix3Xd& J_x = dx();
            for (int col : curve.columns) (*J)(row, col) -= hinge * u.dot(J_x.col(col));
            int column = points.columnOffset(static_cast<std::size_t>(t));
            for (int qi : robot.supportingJoints(link)) {
              (*J)(row, qi) += hinge * u.dot(kin.points.J_WQ_compact.col(column++));
            }
          }
        }
        finishRow(e, J, row, sum_squares);
        ++row;
      });
}

bool CableCost::zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                           Eigen::Ref<Eigen::VectorXd> weights) const {
  std::unique_ptr<CostWorkspace> local;
  CostWorkspace& costs = CostWorkspace::of(workspace, model_, local);
  const CostWorkspace::Kinematics& kin = costs.at(*model_, q, false);
  CableScratch& scratch = costs.cable(cables_);
  const double bound = field_->interpolationBound();
  weights.setZero();
  // Per curve: the smallest slack of its points, and its largest |v|. Visited curve by curve.
  const Curve* current = nullptr;
  double free = 0.0, v_max = 0.0;
  auto close = [&]() {
    if (current == nullptr) return true;
    if (!(free > 0.0)) return false;
    // A point's motion (a) and a sphere's (the other reach) each get half the slack.
    for (Eigen::Index j = 0; j < weights.size(); ++j) {
      const double a =
          current->attach_reach[j] + v_max * current->rotation[j] + current->network_reach[j];
      weights[j] = std::max({weights[j], 2.0 * a / free, 2.0 * current->other_reach[j] / free});
    }
    return true;
  };
  bool ok = true;
  forEachPoint(kin, scratch, q,
               [&](const Curve& curve, const robot::Cable&, const CableScratch::PerCable&, int, int,
                   const Eigen::Vector3d& x, const Eigen::Vector3d& v, const Eigen::Matrix3d&) {
                 if (&curve != current) {
                   ok = ok && close();
                   current = &curve;
                   free = std::numeric_limits<double>::infinity();
                   v_max = 0.0;
                 }
                 v_max = std::max(v_max, v.norm());
                 if (curve.field) {
                   free = std::min(free, field_->freeRadius(x, curve.tube + epsilon_ + bound));
                 }
                 for (int link : curve.other_links) {
                   const Eigen::Vector3d centre = kin.ws.X_WL(link) * model_->boundCenter(link);
                   const double lower =
                       (x - centre).norm() - model_->boundRadius(link) - curve.tube - epsilon_self_;
                   if (lower >= free) continue;  // the bounding sphere's gap does not limit
                   const RobotCollisionModel::LinkSpheres& spheres = model_->linkSpheres(link);
                   for (int t = spheres.first; t < spheres.first + spheres.count; ++t) {
                     free = std::min(free, (x - kin.points.p_WQ.col(t)).norm() - model_->radius(t) -
                                               curve.tube - epsilon_self_);
                   }
                 }
               });
  ok = ok && close();
  if (!ok) return false;
  weights *= 1.0 + 1e-9;  // a move onto the boundary does not cross it by round-off
  return true;
}

double CableCost::clearance(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  CostWorkspace costs(model_, cables_);
  const CostWorkspace::Kinematics& kin = costs.at(*model_, q, false);
  const double bound = field_->interpolationBound();
  double clearance = std::numeric_limits<double>::infinity();
  forEachPoint(kin, costs.cable(cables_), q,
               [&](const Curve& curve, const robot::Cable&, const CableScratch::PerCable&, int, int,
                   const Eigen::Vector3d& x, const Eigen::Vector3d&, const Eigen::Matrix3d&) {
                 if (curve.field) {
                   clearance = std::min(clearance, field_->distance(x) - bound - curve.tube);
                 }
                 for (int link : curve.other_links) {
                   const RobotCollisionModel::LinkSpheres& spheres = model_->linkSpheres(link);
                   for (int t = spheres.first; t < spheres.first + spheres.count; ++t) {
                     clearance = std::min(clearance, (x - kin.points.p_WQ.col(t)).norm() -
                                                         model_->radius(t) - curve.tube);
                   }
                 }
               });
  return clearance;
}

}  // namespace cast::costs
