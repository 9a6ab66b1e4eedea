#include "cast/robot/motion_bounds.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cast::robot {

MotionBounds::MotionBounds(const RobotModel& model, std::span<const double> link_extent) {
  const std::span<const Link> links = model.links();
  if (link_extent.size() != links.size()) {
    throw std::invalid_argument("MotionBounds: expected " + std::to_string(links.size()) +
                                " link extents, got " + std::to_string(link_extent.size()));
  }
  for (std::size_t l = 0; l < links.size(); ++l) {
    if (!(link_extent[l] >= 0.0) || !std::isfinite(link_extent[l])) {
      throw std::invalid_argument("MotionBounds: the extent of link '" + links[l].name +
                                  "' must be finite and >= 0, got " +
                                  std::to_string(link_extent[l]));
    }
  }
  const std::span<const Joint> joints = model.joints();
  terms_.resize(links.size());
  for (std::size_t l = 0; l < links.size(); ++l) {
    // Walk from the link up to the root: `offsets` is the length of the joint offsets between the
    // current joint's frame origin and the link's origin.
    double offsets = 0.0;
    for (int link = static_cast<int>(l); links[static_cast<std::size_t>(link)].parent_joint >= 0;) {
      const Joint& joint = joints[static_cast<std::size_t>(links[link].parent_joint)];
      if (joint.moves()) {
        // A mimic joint moves the link at |multiplier| times its leader's rate.
        const bool mimic = joint.mimic_of >= 0;
        const double rate = mimic ? std::abs(joint.mimic_multiplier) : 1.0;
        const double reach =
            rate * (joint.type == JointType::kPrismatic ? 1.0 : offsets + link_extent[l]);
        terms_[l].push_back(
            {mimic ? joints[joint.mimic_of].q_index : joint.q_index, reach, joint.motion_slot});
      }
      offsets += joint.X_PJ.translation().norm();
      link = joint.parent_link;
    }
    std::sort(terms_[l].begin(), terms_[l].end(),
              [](const Term& a, const Term& b) { return a.slot < b.slot; });
  }
}

double MotionBounds::link(int link, const Eigen::Ref<const Eigen::VectorXd>& delta) const {
  double bound = 0.0;
  for (const Term& term : terms(link)) bound += std::abs(delta[term.q]) * term.reach;
  return bound;
}

namespace {

// Visits the terms of the joints that support one of two links but not both: a merge of the
// two term lists (sorted by slot) that leaves out the joints they share (those move both links
// together; a mimic and its leader are two joints, which move them differently).
template <typename Visit>
void visitPairTerms(std::span<const MotionBounds::Term> a, std::span<const MotionBounds::Term> b,
                    Visit&& visit) {
  std::size_t i = 0, k = 0;
  while (i < a.size() || k < b.size()) {
    if (k == b.size() || (i < a.size() && a[i].slot < b[k].slot)) {
      visit(a[i++]);
    } else if (i == a.size() || b[k].slot < a[i].slot) {
      visit(b[k++]);
    } else {
      ++i;
      ++k;
    }
  }
}

}  // namespace

double MotionBounds::pair(int link_a, int link_b,
                          const Eigen::Ref<const Eigen::VectorXd>& delta) const {
  double bound = 0.0;
  visitPairTerms(terms(link_a), terms(link_b),
                 [&](const Term& term) { bound += std::abs(delta[term.q]) * term.reach; });
  return bound;
}

std::vector<MotionBounds::Term> MotionBounds::pairTerms(int link_a, int link_b) const {
  std::vector<Term> out;
  visitPairTerms(terms(link_a), terms(link_b), [&](const Term& term) { out.push_back(term); });
  return out;
}

}  // namespace cast::robot
