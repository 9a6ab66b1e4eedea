#include "cast/costs/collision_costs.hpp"

#include "hinge_rows.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace cast::costs {

using internal::finishRow;

ObstacleCost::ObstacleCost(std::shared_ptr<const RobotCollisionModel> model,
                           std::shared_ptr<const geometry::DistanceField> field, double epsilon)
    : model_(std::move(model)), field_(std::move(field)), epsilon_(epsilon) {
  int last_link = -1;
  for (int k : model_->obstacleSpheres()) {
    const int link = model_->points().points()[static_cast<std::size_t>(k)].link;
    if (link != last_link) {
      rows_.emplace_back();
      row_link_.push_back(link);
    }
    rows_.back().push_back(k);
    last_link = link;
  }
  for (std::size_t row = 0; row < rows_.size(); ++row) {
    double reach = 0.0, radius = 0.0;
    for (int k : rows_[row]) {
      const robot::LinkPoint& point = model_->points().points()[static_cast<std::size_t>(k)];
      reach = std::max(reach, (point.p_LQ - model_->boundCenter(row_link_[row])).norm());
      radius = std::max(radius, model_->radius(k));
    }
    row_reach_.push_back(reach);
    row_radius_.push_back(radius);
  }
}

bool ObstacleCost::zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                              Eigen::Ref<Eigen::VectorXd> weights) const {
  // A sphere of row r moves by at most sum_j reach_rj |dq_j|, and its hinge stays zero while it
  // moves less than the field's free radius at its level (radius + epsilon + interpolation
  // bound); the largest reach / free radius per joint over the rows bounds them all.
  std::unique_ptr<CostWorkspace> local;
  const auto& slot = CostWorkspace::of(workspace, model_, local).at(*model_, q, false);
  const double bound = field_->interpolationBound();
  weights.setZero();
  for (std::size_t row = 0; row < rows_.size(); ++row) {
    double free = std::numeric_limits<double>::infinity();
    for (int k : rows_[row]) {
      free = std::min(
          free, field_->freeRadius(slot.points.p_WQ.col(k), model_->radius(k) + epsilon_ + bound));
    }
    if (!(free > 0.0)) return false;
    for (const robot::MotionBounds::Term& term : model_->motionBounds().terms(row_link_[row])) {
      weights[term.q] = std::max(weights[term.q], term.reach / free);
    }
  }
  weights *= 1.0 + 1e-9;  // a move onto the boundary does not cross it by round-off
  return true;
}

void ObstacleCost::evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e,
                            graph::BlockRef* J, graph::Workspace* workspace) const {
  std::unique_ptr<CostWorkspace> local;
  const auto& slot = CostWorkspace::of(workspace, model_, local).at(*model_, q, J != nullptr);
  const robot::RobotModel& robot = model_->robot();
  if (J != nullptr) J->setZero();
  Eigen::Vector3d gradient;
  const double bound = field_->interpolationBound();
  for (std::size_t row = 0; row < rows_.size(); ++row) {
    const auto r = static_cast<Eigen::Index>(row);
    // A link whose sphere centres all lie where the field is provably beyond every hinge's reach
    // is zero without a query per sphere (the same value: its hinges are all inactive).
    const int link = row_link_[row];
    const double free = field_->freeRadius(slot.ws.X_WL(link) * model_->boundCenter(link),
                                           row_radius_[row] + epsilon_ + bound);
    if (free > 0.0 && free >= row_reach_[row]) {
      finishRow(e, J, r, 0.0);
      continue;
    }
    double sum_squares = 0.0;
    for (int k : rows_[row]) {
      const Eigen::Vector3d c = slot.points.p_WQ.col(k);
      // Conservative: the interpolated field may overstate the distance by up to its bound.
      const double d = field_->distance(c, J != nullptr ? &gradient : nullptr) - bound;
      const double hinge = model_->radius(k) + epsilon_ - d;
      if (hinge <= 0.0) continue;
      sum_squares += hinge * hinge;
      if (J == nullptr) continue;
      int column = model_->points().columnOffset(static_cast<std::size_t>(k));
      for (int qi : robot.supportingJoints(link)) {
        (*J)(r, qi) -= hinge * gradient.dot(slot.points.J_WQ_compact.col(column++));
      }
    }
    finishRow(e, J, r, sum_squares);
  }
}

SelfCollisionCost::SelfCollisionCost(std::shared_ptr<const RobotCollisionModel> model,
                                     double epsilon)
    : model_(std::move(model)), epsilon_(epsilon) {
  int last_link = -1;
  const auto& pairs = model_->pairs();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    if (pairs[p].link_a != last_link) rows_.emplace_back();
    rows_.back().push_back(static_cast<int>(p));
    last_link = pairs[p].link_a;
    pair_terms_.push_back(model_->motionBounds().pairTerms(pairs[p].link_a, pairs[p].link_b));
  }
}

bool SelfCollisionCost::zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                                   Eigen::Ref<Eigen::VectorXd> weights) const {
  // A pair's gap closes by at most sum_j reach_j |dq_j| over the joints that move its links
  // relative to each other; as for the obstacles, the largest reach / slack per joint bounds
  // every pair.
  std::unique_ptr<CostWorkspace> local;
  const auto& slot = CostWorkspace::of(workspace, model_, local).at(*model_, q, false);
  weights.setZero();
  const auto& pairs = model_->pairs();
  for (std::size_t index = 0; index < pairs.size(); ++index) {
    const RobotCollisionModel::LinkPair& p = pairs[index];
    const auto& terms = pair_terms_[index];
    // The bounding spheres' gap bounds every sphere pair's from below; the spheres only when
    // that gap would raise a weight.
    const Eigen::Vector3d ba = slot.ws.X_WL(p.link_a) * model_->boundCenter(p.link_a);
    const Eigen::Vector3d bb = slot.ws.X_WL(p.link_b) * model_->boundCenter(p.link_b);
    double slack =
        (ba - bb).norm() - model_->boundRadius(p.link_a) - model_->boundRadius(p.link_b) - epsilon_;
    const bool limiting = !(slack > 0.0) || std::any_of(terms.begin(), terms.end(), [&](auto& t) {
      return t.reach / slack > weights[t.q];
    });
    if (limiting) {
      slack = std::numeric_limits<double>::infinity();
      for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
        for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
          slack = std::min(slack, (slot.points.p_WQ.col(s) - slot.points.p_WQ.col(t)).norm() -
                                      model_->radius(s) - model_->radius(t) - epsilon_);
        }
      }
    }
    if (!(slack > 0.0)) return false;
    for (const robot::MotionBounds::Term& term : terms) {
      weights[term.q] = std::max(weights[term.q], term.reach / slack);
    }
  }
  weights *= 1.0 + 1e-9;  // as for the obstacles
  return true;
}

void SelfCollisionCost::evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e,
                                 graph::BlockRef* J, graph::Workspace* workspace) const {
  std::unique_ptr<CostWorkspace> local;
  const auto& slot = CostWorkspace::of(workspace, model_, local).at(*model_, q, J != nullptr);
  const robot::RobotModel& robot = model_->robot();
  const robot::PointSet& points = model_->points();
  if (J != nullptr) J->setZero();
  const auto& pairs = model_->pairs();
  for (std::size_t row = 0; row < rows_.size(); ++row) {
    const auto r = static_cast<Eigen::Index>(row);
    double sum_squares = 0.0;
    for (int index : rows_[row]) {
      const RobotCollisionModel::LinkPair& p = pairs[static_cast<std::size_t>(index)];
      const Eigen::Vector3d ba = slot.ws.X_WL(p.link_a) * model_->boundCenter(p.link_a);
      const Eigen::Vector3d bb = slot.ws.X_WL(p.link_b) * model_->boundCenter(p.link_b);
      if ((ba - bb).norm() >=
          model_->boundRadius(p.link_a) + model_->boundRadius(p.link_b) + epsilon_) {
        continue;  // broad phase: no sphere pair of these links can be within the margin
      }
      for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
        const Eigen::Vector3d cs = slot.points.p_WQ.col(s);
        for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
          const Eigen::Vector3d delta = cs - slot.points.p_WQ.col(t);
          const double distance = delta.norm();
          const double hinge = model_->radius(s) + model_->radius(t) + epsilon_ - distance;
          if (hinge <= 0.0) continue;
          sum_squares += hinge * hinge;
          if (J == nullptr || distance <= 0.0) continue;  // coincident centres: no direction
          const Eigen::Vector3d u = delta / distance;
          int column = points.columnOffset(static_cast<std::size_t>(s));
          for (int qi : robot.supportingJoints(p.link_a)) {
            (*J)(r, qi) -= hinge * u.dot(slot.points.J_WQ_compact.col(column++));
          }
          column = points.columnOffset(static_cast<std::size_t>(t));
          for (int qi : robot.supportingJoints(p.link_b)) {
            (*J)(r, qi) += hinge * u.dot(slot.points.J_WQ_compact.col(column++));
          }
        }
      }
    }
    finishRow(e, J, r, sum_squares);
  }
}

JointLimitCost::JointLimitCost(const robot::RobotModel& model, double margin)
    : lower_(model.lowerLimits().array() + margin), upper_(model.upperLimits().array() - margin) {
  if ((lower_.array() > upper_.array()).any()) {
    throw std::invalid_argument("JointLimitCost: the margin leaves no range for a joint");
  }
}

bool JointLimitCost::zeroRegion(const graph::StateRef& q, graph::Workspace*,
                                Eigen::Ref<Eigen::VectorXd> weights) const {
  // Each joint may move by its slack: the sum of the moves over the slacks <= 1 keeps every one
  // within its own (the slacks shrunk by a relative 1e-9, so that a move onto the boundary does
  // not cross it by round-off).
  weights = (q - lower_).cwiseMin(upper_ - q);  // the slacks
  if (!(weights.minCoeff() > 0.0)) return false;
  weights = (1.0 + 1e-9) * weights.cwiseInverse();
  return true;
}

void JointLimitCost::evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e,
                              graph::BlockRef* J, graph::Workspace*) const {
  e = q - q.cwiseMax(lower_).cwiseMin(upper_);
  if (J != nullptr) {
    J->setZero();
    for (Eigen::Index i = 0; i < q.size(); ++i) {
      if (q[i] > upper_[i] || q[i] < lower_[i]) (*J)(i, i) = 1.0;
    }
  }
}

}  // namespace cast::costs
