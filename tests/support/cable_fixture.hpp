#pragma once
// Small deterministic cable models for bar_lab's curve cables: per branch a tanh MLP from the
// cable's 5 inputs through 16 hidden units to the 24 nodal residuals (N = 10), weights drawn from
// a seeded generator, residuals of a few to 20 cm: the shapes are not a simulation's, but the
// cable cost's algebra is the same.

#include "cast/cable/cable_envelope.hpp"
#include "cast/cable/cable_model.hpp"
#include "support/bar_lab.hpp"

#include <memory>
#include <random>

namespace cast::testing {

inline cable::Mlp randomCableNetwork(int inputs, int outputs, std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  auto layer = [&](int rows, int cols, double scale) {
    cable::MlpLayer out{Eigen::MatrixXd(rows, cols), Eigen::VectorXd(rows)};
    for (Eigen::Index r = 0; r < rows; ++r) {
      for (Eigen::Index c = 0; c < cols; ++c) out.weights(r, c) = scale * normal(rng);
      out.bias[r] = 0.5 * scale * normal(rng);
    }
    return out;
  };
  return cable::Mlp({layer(16, inputs, 0.8), layer(outputs, 16, 0.03)});
}

/// One model per curve cable of bar_lab (nullptr for the enveloped ones), `branches` each.
inline std::shared_ptr<const cable::CableModels> barLabCableModels(int branches = 2,
                                                                   unsigned seed = 11) {
  const auto robot = barLab();
  std::mt19937 rng(seed);
  auto models = std::make_shared<cable::CableModels>();
  for (const robot::Cable& c : robot->cables()) {
    if (c.model != robot::Cable::Model::kCurve) {
      models->curves.push_back(nullptr);
      continue;
    }
    std::vector<std::string> names;
    Eigen::VectorXd lower(static_cast<Eigen::Index>(c.inputs.size()));
    Eigen::VectorXd upper(lower.size());
    for (std::size_t k = 0; k < c.inputs.size(); ++k) {
      const robot::Joint& joint = robot->actuatedJoint(c.inputs[k]);
      names.push_back(joint.name);
      lower[static_cast<Eigen::Index>(k)] = joint.limits.lower;
      upper[static_cast<Eigen::Index>(k)] = joint.limits.upper;
    }
    std::vector<cable::Mlp> networks;
    for (int b = 0; b < branches; ++b) {
      networks.push_back(randomCableNetwork(static_cast<int>(c.inputs.size()), 24, rng));
    }
    models->curves.push_back(std::make_shared<const cable::CableModel>(robot->name(), c.name, names, lower,
                                                                upper, 10, std::move(networks),
                                                                cable::CableModelFigures{}));
  }
  return models;
}

/// `cables` with a small two-bin envelope on each enveloped cable of bar_lab (gravity along
/// link_5's -z: two spheres below the wrist bracket; along +z: three above it; the spheres'
/// radii hold the hose radius), independent of the committed files.
inline std::shared_ptr<const cable::CableModels> withTestEnvelopes(
    std::shared_ptr<const cable::CableModels> cables) {
  const auto robot = barLab();
  auto out = std::make_shared<cable::CableModels>(*cables);
  for (const robot::Cable& c : robot->cables()) {
    if (c.model != robot::Cable::Model::kEnvelope) {
      out->envelopes.push_back(nullptr);
      continue;
    }
    auto e = std::make_shared<cable::CableEnvelope>();
    e->robot = robot->name();
    e->cable = c.name;
    e->link = robot->links()[static_cast<std::size_t>(c.frame_link)].name;
    e->radius_m = c.radius_m;
    e->rest_length_m = c.rest_length_m;
    e->bins.push_back({Eigen::Vector3d(0, 0, -1),
                       {{Eigen::Vector3d(0.06, 0.35, -0.15), 0.12},
                        {Eigen::Vector3d(0.08, 0.2, -0.25), 0.10}}});
    e->bins.push_back({Eigen::Vector3d(0, 0, 1),
                       {{Eigen::Vector3d(0.06, 0.35, 0.15), 0.12},
                        {Eigen::Vector3d(0.08, 0.2, 0.25), 0.10},
                        {Eigen::Vector3d(0.09, 0.0, 0.3), 0.08}}});
    out->envelopes.push_back(std::move(e));
  }
  return out;
}

}  // namespace cast::testing
