// GET /v1/robots/{id}/cable on the real cast-server over loopback: both arms' predicted cable
// curves (every branch of every learned cable, world frame, from one attachment to the other)
// and the tool loops' envelope spheres, moving with the joints; bad joint values named.

#include "cast/cable/cable_envelope.hpp"
#include "cast/robot/kinematics.hpp"
#include "server_process.hpp"
#include "support/bar_lab.hpp"

namespace {

using namespace cast_test;

class CablePreview : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = std::make_unique<ServerProcess>(std::vector<std::string>{});
  }
  static void TearDownTestSuite() { server_.reset(); }
  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> CablePreview::server_;

Eigen::Vector3d point(const json& p) {
  return {p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>()};
}

TEST_F(CablePreview, CurvesRunBetweenTheAttachmentsAndEnvelopesRideOnLinkFive) {
  const auto model = cast::testing::barLab();
  std::vector<double> values(18, 0.0);
  values[0] = 1.0;   // bridge1 x
  values[3] = 0.5;   // robot1 joint 1
  values[6] = 0.7;   // robot1 joint 4
  values[8] = -1.2;  // robot1 joint 6
  Eigen::VectorXd q(18);
  for (int i = 0; i < 18; ++i) q[i] = values[static_cast<std::size_t>(i)];
  cast::robot::KinematicsWorkspace ws(*model);
  cast::robot::forwardKinematics(*model, ws, q);

  auto client = server_->client();
  const json answer =
      getJson(client, "/v1/robots/bar_lab/cable?joint_values=" + jointValues(values));
  const json& cables = answer.at("cables");
  ASSERT_EQ(cables.size(), model->cables().size());
  ASSERT_EQ(answer.at("joint_values").size(), 18u);
  const auto envelopes =
      cast::cable::loadCableEnvelopes(*model, cast::robot::builtinRobotsDir() / "bar_lab");
  std::size_t envelope = 0;
  for (std::size_t c = 0; c < cables.size(); ++c) {
    const cast::robot::Cable& cable = model->cables()[c];
    const json& entry = cables.at(c);
    SCOPED_TRACE(cable.name);
    EXPECT_EQ(entry.at("name"), cable.name);
    EXPECT_EQ(entry.at("group"), cable.group);
    EXPECT_EQ(entry.at("radius_m").get<double>(), cable.radius_m);
    if (cable.model == cast::robot::Cable::Model::kEnvelope) {
      EXPECT_EQ(entry.at("model"), "envelope");
      const cast::cable::CableEnvelope& e = envelopes.at(envelope++);
      // The bin of the configuration's joint-6 sector and gravity in link_5.
      const auto& bin = e.spheresFor(
          ws.X_WL(cable.frame_link).linear().transpose() * Eigen::Vector3d(0.0, 0.0, -1.0),
          q[cable.inputs.back()]);
      ASSERT_EQ(entry.at("spheres").size(), bin.size());
      for (std::size_t k = 0; k < bin.size(); ++k) {
        const json& s = entry.at("spheres").at(k);
        const Eigen::Vector3d expected = ws.X_WL(cable.frame_link) * bin[k].center;
        EXPECT_LT((point(s.at("center")) - expected).norm(), 1e-9);
        EXPECT_EQ(s.at("radius").get<double>(), bin[k].radius);
      }
      continue;
    }
    EXPECT_EQ(entry.at("model"), "curve");
    ASSERT_TRUE(entry.at("learned").get<bool>()) << "bar_lab ships its forearm models";
    EXPECT_GT(entry.at("test_p99_m").get<double>(), 0.0);
    ASSERT_GE(entry.at("branches").size(), 1u);
    const Eigen::Vector3d p_a = ws.X_WL(cable.link_a) * cable.p_a;
    const Eigen::Vector3d p_b = ws.X_WL(cable.link_b) * cable.p_b;
    for (const json& branch : entry.at("branches")) {
      const json& points = branch.at("points");
      ASSERT_EQ(points.size(), 16u);
      EXPECT_LT((point(points.front()) - p_a).norm(), 1e-9);
      EXPECT_LT((point(points.back()) - p_b).norm(), 1e-9);
      // A hose of 0.58 m: the predicted curve is about that long (not a straight chord).
      double length = 0.0;
      for (std::size_t k = 1; k < points.size(); ++k) {
        length += (point(points.at(k)) - point(points.at(k - 1))).norm();
      }
      EXPECT_GT(length, (p_b - p_a).norm());
      EXPECT_LT(length, 1.5 * cable.rest_length_m);
    }
  }
  EXPECT_EQ(envelope, 2u);

  // robot2 did not move: its cables are where they are at zero.
  const json at_zero = getJson(client, "/v1/robots/bar_lab/cable").at("cables");
  for (std::size_t c = 0; c < cables.size(); ++c) {
    const bool robot2 = model->cables()[c].group == "robot2";
    EXPECT_EQ(at_zero.at(c) == cables.at(c), robot2) << model->cables()[c].name;
  }
}

TEST_F(CablePreview, BadJointValuesAndUnknownRobotsAreNamed) {
  auto client = server_->client();
  const std::string base = "/v1/robots/bar_lab/cable?joint_values=";
  {
    const auto res = client.Get((base + zeros(17)).c_str());
    expectError(res, 400, -100, "INVALID_REQUEST", "/query/joint_values");
    ASSERT_TRUE(res);
    EXPECT_NE(res->body.find("expected 18 joint values, got 17"), std::string::npos) << res->body;
  }
  std::vector<double> values(18, 0.0);
  values[4] = 9.0;  // robot1 joint 2 beyond its limits
  expectError(client.Get((base + jointValues(values)).c_str()), 400, -100, "INVALID_REQUEST",
              "/query/joint_values/4");
  expectError(client.Get("/v1/robots/no_such_robot/cable"), 404, -104, "NOT_FOUND");
  expectHealthy(*server_);
}

}  // namespace
