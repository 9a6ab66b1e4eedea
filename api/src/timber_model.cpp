#include "cast/api/timber_model.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/compas_mesh.hpp"
#include "cast/api/json_path.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>

namespace cast::api {

namespace {

ApiError invalid(const std::string& path, const std::string& message) {
  return ApiError(ErrorCode::kInvalidRequest, path, message);
}

const nlohmann::json& field(const nlohmann::json& object, const std::string& path,
                            const char* key) {
  if (!object.is_object() || !object.contains(key)) {
    throw invalid(jsonPointerChild(path, key), "missing");
  }
  return object.at(key);
}

double positive(const nlohmann::json& object, const std::string& path, const char* key) {
  const nlohmann::json& value = field(object, path, key);
  if (!value.is_number() || !(value.get<double>() > 0.0) || !std::isfinite(value.get<double>())) {
    throw invalid(jsonPointerChild(path, key), "expected a positive number");
  }
  return value.get<double>();
}

// The model's order: the graph's nodes by their integer keys, each naming its element.
std::vector<std::string> graphOrder(const nlohmann::json& data) {
  std::vector<std::pair<long long, std::string>> nodes;
  if (data.contains("graph") && data.at("graph").is_object() && data.at("graph").contains("node") &&
      data.at("graph").at("node").is_object()) {
    for (const auto& [key, node] : data.at("graph").at("node").items()) {
      long long index = 0;
      const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), index);
      if (ec != std::errc() || end != key.data() + key.size() || !node.is_object() ||
          !node.contains("element") || !node.at("element").is_string()) {
        continue;
      }
      nodes.emplace_back(index, node.at("element").get<std::string>());
    }
  }
  std::sort(nodes.begin(), nodes.end());
  std::vector<std::string> order;
  for (auto& [index, guid] : nodes) order.push_back(std::move(guid));
  return order;
}

// Each joint's location from the graph's edges: {joint guid: point (model units)}.
std::map<std::string, Eigen::Vector3d> jointLocations(const nlohmann::json& data) {
  std::map<std::string, Eigen::Vector3d> out;
  if (!data.contains("graph") || !data.at("graph").is_object() ||
      !data.at("graph").contains("edge") || !data.at("graph").at("edge").is_object()) {
    return out;
  }
  for (const auto& [u, neighbours] : data.at("graph").at("edge").items()) {
    if (!neighbours.is_object()) continue;
    for (const auto& [v, edge] : neighbours.items()) {
      if (!edge.is_object() || !edge.contains("joints") || !edge.at("joints").is_string() ||
          !edge.contains("candidates")) {
        continue;
      }
      const nlohmann::json& candidate = edge.at("candidates");
      const nlohmann::json* data_of =
          candidate.is_object() && candidate.contains("data") ? &candidate.at("data") : &candidate;
      if (!data_of->is_object() || !data_of->contains("location")) continue;
      const nlohmann::json& location = data_of->at("location");
      const nlohmann::json& xyz =
          location.is_object() && location.contains("data") ? location.at("data") : location;
      if (!xyz.is_array() || xyz.size() != 3 ||
          !std::all_of(xyz.begin(), xyz.end(), [](const nlohmann::json& c) {
            return c.is_number() && std::isfinite(c.get<double>());
          })) {
        continue;
      }
      out[edge.at("joints").get<std::string>()] = {xyz[0].get<double>(), xyz[1].get<double>(),
                                                   xyz[2].get<double>()};
    }
  }
  return out;
}

}  // namespace

TimberModel timberModelFromJson(const nlohmann::json& value, double metres_per_unit,
                                const std::string& at) {
  const CompasData model =
      compasData(value, at, {"compas_timber.model/TimberModel"}, "a compas_timber TimberModel");
  const nlohmann::json& data = *model.data;
  const std::string elements_path = jsonPointerChild(model.path, "elements");
  const nlohmann::json& elements = field(data, model.path, "elements");
  if (!elements.is_object()) throw invalid(elements_path, "expected {guid: Beam}");

  std::vector<std::string> order = graphOrder(data);
  for (const auto& [guid, element] : elements.items()) {
    if (std::find(order.begin(), order.end(), guid) == order.end()) order.push_back(guid);
  }
  TimberModel out;
  std::map<std::string, std::size_t> index;
  for (const std::string& guid : order) {
    if (!elements.contains(guid)) continue;  // a graph node of another kind of element
    const std::string path = jsonPointerChild(elements_path, guid);
    const CompasData beam =
        compasData(elements.at(guid), path, {"compas_timber.elements/Beam"}, "a Beam");
    const nlohmann::json& b = *beam.data;
    TimberBeam member;
    member.id = guid;
    member.name = b.contains("name") && b.at("name").is_string()
                      ? b.at("name").get<std::string>()
                      : elements.at(guid).value("name", guid);
    const double length = positive(b, beam.path, "length") * metres_per_unit;
    const double width = positive(b, beam.path, "width") * metres_per_unit;
    const double height = positive(b, beam.path, "height") * metres_per_unit;
    Eigen::Isometry3d X_MS =
        compasFrameFromJson(field(b, beam.path, "frame"), jsonPointerChild(beam.path, "frame"));
    X_MS.translation() *= metres_per_unit;
    // The frame is at the start of the centreline; the box is centred on the line.
    member.X_MB = X_MS * Eigen::Translation3d(0.5 * length, 0.0, 0.0);
    member.size = {length, width, height};
    index[guid] = out.beams.size();
    out.beams.push_back(std::move(member));
  }
  if (out.beams.empty()) throw invalid(elements_path, "the model has no beams");
  out.elements_path = elements_path;

  const std::map<std::string, Eigen::Vector3d> locations = jointLocations(data);
  if (data.contains("joints")) {
    const std::string joints_path = jsonPointerChild(model.path, "joints");
    const nlohmann::json& joints = data.at("joints");
    if (!joints.is_object()) throw invalid(joints_path, "expected {guid: joint}");
    for (const auto& [guid, joint] : joints.items()) {
      const std::string path = jsonPointerChild(joints_path, guid);
      const nlohmann::json& j =
          joint.is_object() && joint.contains("data") ? joint.at("data") : joint;
      const nlohmann::json& beams = field(j, path, "element_guids");
      const std::string beams_path = jsonPointerChild(path, "element_guids");
      if (!beams.is_array() || beams.size() != 2 || !beams[0].is_string() ||
          !beams[1].is_string()) {
        throw invalid(beams_path, "expected the guids of two beams");
      }
      TimberJoint out_joint;
      out_joint.id = guid;
      const std::string dtype = joint.is_object() ? joint.value("dtype", std::string()) : "";
      out_joint.kind = dtype.substr(dtype.find('/') == std::string::npos ? 0 : dtype.find('/') + 1);
      if (out_joint.kind.empty()) out_joint.kind = j.value("name", std::string("joint"));
      for (int k = 0; k < 2; ++k) {
        const std::string beam = beams[static_cast<std::size_t>(k)].get<std::string>();
        const auto it = index.find(beam);
        if (it == index.end()) {
          throw invalid(
              jsonPointerChild(beams_path, static_cast<std::size_t>(k)),
              "joint '" + guid + "' names beam '" + beam + "', which is not a beam of the model");
        }
        (k == 0 ? out_joint.first : out_joint.second) = it->second;
      }
      if (out_joint.first == out_joint.second) {
        throw invalid(beams_path, "joint '" + guid + "' joins a beam to itself");
      }
      if (const auto it = locations.find(guid); it != locations.end()) {
        out_joint.location = it->second * metres_per_unit;
      }
      out.joints.push_back(std::move(out_joint));
    }
  }
  return out;
}


}  // namespace cast::api
