#include "cast/api/execution_json.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <string_view>

namespace cast::api {
namespace {

using json = nlohmann::json;
using planning::ExecutionMeasurement;

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw ApiError(ErrorCode::kInvalidRequest, path, what);
}

// A cost term's sigma in a stored plan's "optimized" record.
std::string sigmaKey(std::string_view term) {
  return "sigma_" + std::string(term);
}

Eigen::VectorXd numbers(const json& value, const std::string& path, std::size_t count) {
  if (!value.is_array() || value.size() != count) {
    bad(path, "expected an array of " + std::to_string(count) + " numbers");
  }
  Eigen::VectorXd out(static_cast<Eigen::Index>(count));
  for (std::size_t i = 0; i < count; ++i) {
    if (!value[i].is_number() || !std::isfinite(value[i].get<double>())) {
      bad(path + "/" + std::to_string(i), "expected a finite number");
    }
    out[static_cast<Eigen::Index>(i)] = value[i].get<double>();
  }
  return out;
}

// A sigma: one positive number for every joint, or one per joint.
Eigen::VectorXd sigmas(const json& value, const std::string& path, std::size_t count) {
  Eigen::VectorXd out =
      value.is_number()
          ? Eigen::VectorXd::Constant(static_cast<Eigen::Index>(count), value.get<double>())
          : numbers(value, path, count);
  for (Eigen::Index i = 0; i < out.size(); ++i) {
    if (!(out[i] > 0.0) || !std::isfinite(out[i])) {
      bad(path, "every sigma must be positive, got " + std::to_string(out[i]));
    }
  }
  return out;
}

ExecutionMeasurement measurementFromJson(const json& m, const std::string& path,
                                         const robot::RobotModel& model) {
  if (!m.is_object()) bad(path, "expected a measurement object");
  for (const auto& [key, unused] : m.items()) {
    if (key != "t" && key != "joint_values" && key != "group" && key != "joint_velocities" &&
        key != "sigma" && key != "sigma_velocity") {
      bad(path + "/" + key,
          "unknown field (expected t, joint_values, group, joint_velocities, "
          "sigma, sigma_velocity)");
    }
  }
  planning::ExecutionMeasurement out;
  if (!m.contains("t") || !m.at("t").is_number() || !std::isfinite(m.at("t").get<double>()) ||
      m.at("t").get<double>() < 0.0) {
    bad(path + "/t", "expected the execution time in s (a finite number >= 0)");
  }
  out.t = m.at("t").get<double>();
  if (m.contains("group")) {
    if (!m.at("group").is_string()) bad(path + "/group", "expected a group name");
    const std::string name = m.at("group").get<std::string>();
    bool found = false;
    for (const robot::Group& group : model.groups()) {
      if (group.name == name) {
        out.joints = group.q_indices;
        found = true;
      }
    }
    if (!found) {
      throw ApiError(ErrorCode::kInvalidGroupName, path + "/group",
                     "unknown group '" + name.substr(0, 64) + "'");
    }
  } else {
    for (int j = 0; j < model.dof(); ++j) out.joints.push_back(j);
  }
  const std::size_t count = out.joints.size();
  if (!m.contains("joint_values")) bad(path + "/joint_values", "missing");
  out.q = numbers(m.at("joint_values"), path + "/joint_values", count);
  Eigen::VectorXd defaults(static_cast<Eigen::Index>(count));
  for (std::size_t i = 0; i < count; ++i) {
    defaults[static_cast<Eigen::Index>(i)] =
        model.actuatedJoint(out.joints[i]).type == robot::JointType::kPrismatic ? kSigmaPrismatic
                                                                                : kSigmaRevolute;
  }
  out.sigma_q = m.contains("sigma") ? sigmas(m.at("sigma"), path + "/sigma", count) : defaults;
  if (m.contains("joint_velocities")) {
    out.qd = numbers(m.at("joint_velocities"), path + "/joint_velocities", count);
    out.sigma_qd =
        m.contains("sigma_velocity")
            ? sigmas(m.at("sigma_velocity"), path + "/sigma_velocity", count)
            : Eigen::VectorXd::Constant(static_cast<Eigen::Index>(count), kSigmaVelocity);
  } else if (m.contains("sigma_velocity")) {
    bad(path + "/sigma_velocity", "given without joint_velocities");
  }
  return out;
}

}  // namespace

std::vector<planning::ExecutionMeasurement> measurementsFromJson(const json& body,
                                                                 const robot::RobotModel& model) {
  if (!body.is_object()) bad("", "expected a JSON object");
  std::vector<planning::ExecutionMeasurement> out;
  if (!body.contains("measurements")) {
    out.push_back(measurementFromJson(body, "", model));
    return out;
  }
  const json& list = body.at("measurements");
  if (!list.is_array() || list.empty()) bad("/measurements", "expected a non-empty array");
  if (list.size() > kMaxBatch) {
    bad("/measurements", "at most " + std::to_string(kMaxBatch) + " measurements per batch, got " +
                             std::to_string(list.size()));
  }
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string path = "/measurements/" + std::to_string(i);
    out.push_back(measurementFromJson(list[i], path, model));
    if (i > 0 && !(out[i].t > out[i - 1].t)) {
      throw ApiError(ErrorCode::kMeasurementOutOfOrder, path + "/t",
                     "times must increase: " + std::to_string(out[i].t) + " s after " +
                         std::to_string(out[i - 1].t) + " s");
    }
  }
  return out;
}

json optimizedJson(const planning::PlanResult::Optimized& optimized) {
  json states = json::array();
  for (const Eigen::VectorXd& x : optimized.states) {
    states.push_back(std::vector<double>(x.data(), x.data() + x.size()));
  }
  json out = {{"states", states}, {"fixed_joints", optimized.fixed_joints}};
  const auto& terms = planning::costTerms();
  for (std::size_t k = 0; k < terms.size(); ++k) {
    out[sigmaKey(terms[k].name)] = optimized.sigmas.values()[k];
  }
  return out;
}

planning::PlanResult::Optimized optimizedFromJson(const json& value, int dof) {
  planning::PlanResult::Optimized out;
  if (!value.is_object() || !value.contains("states") || !value.at("states").is_array() ||
      value.at("states").size() < 2) {
    bad("/optimized/states", "expected at least 2 support states");
  }
  const json& states = value.at("states");
  for (std::size_t i = 0; i < states.size(); ++i) {
    out.states.push_back(numbers(states[i], "/optimized/states/" + std::to_string(i),
                                 2 * static_cast<std::size_t>(dof)));
  }
  // Each term's sigma as the plan's attempt had it; a term the plan predates keeps its default.
  for (const planning::CostTerm& term : planning::costTerms()) {
    const std::string key = sigmaKey(term.name);
    if (!value.contains(key)) continue;
    const json& sigma = value.at(key);
    if (!sigma.is_number() || !(sigma.get<double>() > 0) || !std::isfinite(sigma.get<double>())) {
      bad("/optimized/" + key, "expected a positive number");
    }
    out.sigmas.set(term.name, sigma.get<double>());
  }
  if (!value.contains("fixed_joints") || !value.at("fixed_joints").is_array()) {
    bad("/optimized/fixed_joints", "expected an array of joint indices");
  }
  for (const json& j : value.at("fixed_joints")) {
    if (!j.is_number_integer() || j.get<int>() < 0 || j.get<int>() >= dof) {
      bad("/optimized/fixed_joints", "expected joint indices in [0, dof)");
    }
    out.fixed_joints.push_back(j.get<int>());
  }
  return out;
}

}  // namespace cast::api
