#pragma once
// The one finite-difference helper of the test suite: central differences of a vector function,
// for checking every analytic Jacobian in the project (GTSAM's factorTesting idea).

#include <Eigen/Core>

#include <functional>

namespace cast::testing {

/// d f / d x at x by central differences with step h: column i is (f(x + h e_i) - f(x - h e_i))
/// / 2h. f must return vectors of one fixed size.
inline Eigen::MatrixXd centralDifferences(
    const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
    double h = 1e-6) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  Eigen::VectorXd xp = x;
  Eigen::VectorXd xm = x;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    xp[i] = x[i] + h;
    xm[i] = x[i] - h;
    J.col(i) = (f(xp) - f(xm)) / (2.0 * h);
    xp[i] = x[i];
    xm[i] = x[i];
  }
  return J;
}

}  // namespace cast::testing
