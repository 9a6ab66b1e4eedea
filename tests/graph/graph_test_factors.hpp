#pragma once
// Factors for the graph tests: a linear factor (exact least-squares problems), the Rosenbrock
// residuals, a hinge factor with inactive (all-zero) rows, a factor that pads another with zero
// rows, and one that turns non-finite where asked.

#include "cast/graph/factor.hpp"

#include <Eigen/Core>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <utility>
#include <vector>

namespace cast::graph::testing {

/// e = sum_k A_k x_{keys[k]} - b.
class LinearFactor final : public Factor {
 public:
  LinearFactor(std::vector<int> keys, std::vector<Eigen::MatrixXd> A, Eigen::VectorXd b,
               std::shared_ptr<const NoiseModel> noise)
      : Factor(std::move(keys), std::move(noise)), A_(std::move(A)), b_(std::move(b)) {}

  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext&) const {
    Eigen::VectorXd e = -b_;
    for (std::size_t k = 0; k < keys().size(); ++k) {
      e.noalias() += A_[k] * values[keys()[k]];
      if (H != nullptr) (*H)[k] = A_[k];
    }
    return e;
  }

  bool linear() const override { return true; }

  const std::vector<Eigen::MatrixXd>& A() const { return A_; }
  const Eigen::VectorXd& b() const { return b_; }

 private:
  std::vector<Eigen::MatrixXd> A_;
  Eigen::VectorXd b_;
};

/// The Rosenbrock residuals of scalar variables x, y: e = [1 - x; 10 (y - x^2)]. A chain of them
/// over x_0 .. x_{n-1} is the extended Rosenbrock function, minimum at x_i = 1 (error 0).
class RosenbrockFactor final : public Factor {
 public:
  RosenbrockFactor(int x, int y) : Factor({x, y}, NoiseModel::isotropic(2, 1.0)) {}

  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext&) const {
    const double x = values[keys()[0]][0];
    const double y = values[keys()[1]][0];
    if (H != nullptr) {
      (*H)[0] << -1.0, -20.0 * x;
      (*H)[1] << 0.0, 10.0;
    }
    return Eigen::Vector2d(1.0 - x, 10.0 * (y - x * x));
  }
};

/// Hinges e_r = max(0, c_r - a_r^T x) on one variable: rows with a_r^T x >= c_r are exactly
/// zero in e and H (like inactive collision spheres).
class HingeFactor final : public Factor {
 public:
  HingeFactor(int key, Eigen::MatrixXd a, Eigen::VectorXd c,
              std::shared_ptr<const NoiseModel> noise)
      : Factor({key}, std::move(noise)), a_(std::move(a)), c_(std::move(c)) {}

  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext&) const {
    Eigen::VectorXd e(dim());
    const Eigen::VectorXd& x = values[keys()[0]];
    for (int r = 0; r < dim(); ++r) {
      const double margin = c_[r] - a_.row(r).dot(x);
      e[r] = margin > 0.0 ? margin : 0.0;
      if (H != nullptr && margin > 0.0) (*H)[0].row(r) = -a_.row(r);  // H arrives zero-filled
    }
    return e;
  }

 private:
  Eigen::MatrixXd a_;
  Eigen::VectorXd c_;
};

/// Another factor's error with zero rows inserted: row positions `rows` of the padded error
/// come from the inner factor, all others are 0 (error and Jacobian).
class PaddedFactor final : public Factor {
 public:
  PaddedFactor(std::shared_ptr<const Factor> inner, std::vector<int> rows,
               std::shared_ptr<const NoiseModel> noise)
      : Factor(inner->keys(), std::move(noise)), inner_(std::move(inner)), rows_(std::move(rows)) {}

  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext& ctx) const {
    std::vector<Eigen::MatrixXd> inner_H;
    if (H != nullptr) {
      for (const int key : keys()) {
        inner_H.push_back(Eigen::MatrixXd::Zero(inner_->dim(), values[key].size()));
      }
    }
    const Eigen::VectorXd inner_e = inner_->error(values, H != nullptr ? &inner_H : nullptr, ctx);
    Eigen::VectorXd e = Eigen::VectorXd::Zero(dim());
    for (std::size_t i = 0; i < rows_.size(); ++i) {
      e[rows_[i]] = inner_e[static_cast<Eigen::Index>(i)];
      if (H != nullptr) {
        for (std::size_t k = 0; k < keys().size(); ++k) {
          (*H)[k].row(rows_[i]) = inner_H[k].row(static_cast<Eigen::Index>(i));
        }
      }
    }
    return e;
  }

 private:
  std::shared_ptr<const Factor> inner_;
  std::vector<int> rows_;
};

/// e = x - target on one variable, but non-finite where asked: always (error), only in the
/// Jacobian, or in the error wherever x[0] > threshold.
class NonFiniteFactor final : public Factor {
 public:
  enum class Where { kError, kJacobian, kAboveThreshold };
  NonFiniteFactor(int key, Eigen::VectorXd target, Where where, double threshold = 0.0)
      : Factor({key}, NoiseModel::isotropic(static_cast<int>(target.size()), 1.0)),
        target_(std::move(target)),
        where_(where),
        threshold_(threshold) {}

  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext&) const {
    const Eigen::VectorXd& x = values[keys()[0]];
    Eigen::VectorXd e = x - target_;
    if (H != nullptr) {
      (*H)[0].setIdentity();
      if (where_ == Where::kJacobian) (*H)[0](0, 0) = std::numeric_limits<double>::quiet_NaN();
    }
    if (where_ == Where::kError || (where_ == Where::kAboveThreshold && x[0] > threshold_)) {
      e[0] = std::numeric_limits<double>::quiet_NaN();
    }
    return e;
  }

 private:
  Eigen::VectorXd target_;
  Where where_;
  double threshold_;
};

inline Eigen::MatrixXd randomMatrix(int rows, int cols, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (int j = 0; j < cols; ++j) {
    for (int i = 0; i < rows; ++i) m(i, j) = normal(rng);
  }
  return m;
}

inline Eigen::MatrixXd randomSpd(int n, std::mt19937& rng) {
  const Eigen::MatrixXd a = randomMatrix(n, n, rng);
  return a * a.transpose() + n * Eigen::MatrixXd::Identity(n, n);
}

}  // namespace cast::graph::testing
