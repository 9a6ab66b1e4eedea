// Every analytic Jacobian against central finite differences at random configurations.

#include "cast/robot/kinematics.hpp"
#include "support/bar_lab.hpp"
#include "support/finite_difference.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::robot {
namespace {

constexpr int kConfigurations = 50;
constexpr double kMaxError = 1e-6;

class Jacobians : public ::testing::Test {
 protected:
  Eigen::Isometry3d pose(const Eigen::VectorXd& q, int link) {
    forwardKinematics(*model_, fd_ws_, q);
    return fd_ws_.X_WL(link);
  }

  std::shared_ptr<const RobotModel> model_ = testing::barLab();
  KinematicsWorkspace ws_{*model_};
  KinematicsWorkspace fd_ws_{*model_};
  std::mt19937 rng_{20261214};
};

TEST_F(Jacobians, FrameJacobianOfEveryLinkMatchesFiniteDifferences) {
  double worst = 0.0;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model_->dof());
  for (int trial = 0; trial < kConfigurations; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(*model_, rng_);
    forwardKinematics(*model_, ws_, q);
    for (int link = 0; link < static_cast<int>(model_->links().size()); ++link) {
      frameJacobian(*model_, ws_, link, J);
      const Eigen::Matrix3d R0 = pose(q, link).linear();
      // Angular rows: w with skew(w) = dR/dq R^T, linearised about q by the rotation vector of
      // R(q') R0^T; linear rows: the origin.
      const Eigen::MatrixXd numeric = testing::centralDifferences(
          [&](const Eigen::VectorXd& x) {
            const Eigen::Isometry3d X = pose(x, link);
            const Eigen::AngleAxisd delta(X.linear() * R0.transpose());
            Eigen::VectorXd out(6);
            out << delta.angle() * delta.axis(), X.translation();
            return out;
          },
          q);
      worst = std::max(worst, (numeric - Eigen::MatrixXd(J)).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LE(worst, kMaxError);
}

TEST_F(Jacobians, PointJacobianMatchesFiniteDifferences) {
  double worst = 0.0;
  Eigen::Matrix3Xd J(3, model_->dof());
  std::uniform_int_distribution<int> pick_link(0, static_cast<int>(model_->links().size()) - 1);
  std::uniform_real_distribution<double> coordinate(-0.5, 0.5);
  for (int trial = 0; trial < kConfigurations; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(*model_, rng_);
    forwardKinematics(*model_, ws_, q);
    for (int point = 0; point < 8; ++point) {
      const int link = pick_link(rng_);
      const Eigen::Vector3d p_LQ(coordinate(rng_), coordinate(rng_), coordinate(rng_));
      pointJacobian(*model_, ws_, link, p_LQ, J);
      const Eigen::MatrixXd numeric = testing::centralDifferences(
          [&](const Eigen::VectorXd& x) -> Eigen::VectorXd { return pose(x, link) * p_LQ; }, q);
      worst = std::max(worst, (numeric - Eigen::MatrixXd(J)).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LE(worst, kMaxError);
}

TEST_F(Jacobians, BatchPointKinematicsMatchesFiniteDifferencesAndSinglePoints) {
  // 200 points spread over both arms and tools, as the sphere model will use.
  std::vector<int> arm_links;
  for (int l = 0; l < static_cast<int>(model_->links().size()); ++l) {
    if (!model_->supportingJoints(l).empty()) arm_links.push_back(l);
  }
  std::uniform_real_distribution<double> coordinate(-0.3, 0.3);
  std::vector<LinkPoint> points;
  for (int k = 0; k < 200; ++k) {
    points.push_back({arm_links[static_cast<std::size_t>(k) % arm_links.size()],
                      Eigen::Vector3d(coordinate(rng_), coordinate(rng_), coordinate(rng_))});
  }
  const PointSet set(*model_, points);
  PointKinematics kin(set);
  Eigen::Matrix3Xd J_single(3, model_->dof());
  double worst = 0.0;
  for (int trial = 0; trial < kConfigurations; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(*model_, rng_);
    forwardKinematics(*model_, ws_, q);
    computePointKinematics(*model_, ws_, set, kin);
    for (std::size_t k = 0; k < set.size(); ++k) {
      const Eigen::Matrix3Xd J = denseJacobian(*model_, set, kin, k);
      pointJacobian(*model_, ws_, points[k].link, points[k].p_LQ, J_single);
      ASSERT_EQ(J, J_single) << "point " << k;
      ASSERT_TRUE(kin.p_WQ.col(static_cast<Eigen::Index>(k))
                      .isApprox(ws_.X_WL(points[k].link) * points[k].p_LQ));
      if (k % 25 == 0) {  // the dense check above ties every point to the FD-checked single one
        const Eigen::MatrixXd numeric = testing::centralDifferences(
            [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
              return pose(x, points[k].link) * points[k].p_LQ;
            },
            q);
        worst = std::max(worst, (numeric - Eigen::MatrixXd(J)).cwiseAbs().maxCoeff());
      }
    }
  }
  EXPECT_LE(worst, kMaxError);
}

TEST_F(Jacobians, PointSetRejectsAnUnknownLink) {
  try {
    PointSet set(*model_, {{0, Eigen::Vector3d::Zero()}, {999, Eigen::Vector3d::Zero()}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("point 1: link index 999 out of range"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cast::robot
