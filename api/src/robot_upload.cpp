#include "cast/api/robot_upload.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/compas_mesh.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/json_path.hpp"
#include "cast/common/termination.hpp"

#include <cmath>
#include <sstream>

namespace cast::api {

namespace {

ApiError invalid(const std::string& path, const std::string& message) {
  return ApiError(ErrorCode::kInvalidRequest, path, message);
}

// Text for an XML attribute value.
std::string escaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out.push_back(c);
    }
  }
  return out;
}

const nlohmann::json& member(const nlohmann::json& object, const std::string& path,
                             const char* key) {
  if (!object.contains(key)) throw invalid(jsonPointerChild(path, key), "missing");
  return object.at(key);
}

std::string text(const nlohmann::json& value, const std::string& path) {
  if (!value.is_string() || value.get<std::string>().empty()) {
    throw invalid(path, "expected a non-empty string");
  }
  return value.get<std::string>();
}

std::string number(const nlohmann::json& value, const std::string& path) {
  if (!value.is_number() || !std::isfinite(value.get<double>())) {
    throw invalid(path, "expected a finite number");
  }
  std::ostringstream out;
  out.precision(17);
  out << value.get<double>();
  return out.str();
}

std::string vector3(const nlohmann::json& value, const std::string& path) {
  if (!value.is_array() || value.size() != 3) throw invalid(path, "expected 3 finite numbers");
  std::string out;
  for (std::size_t i = 0; i < 3; ++i) {
    if (i > 0) out += ' ';
    out += number(value.at(i), jsonPointerChild(path, i));
  }
  return out;
}

const nlohmann::json& list(const nlohmann::json& value, const std::string& path, const char* what) {
  if (!value.is_array()) throw invalid(path, std::string("expected a list of ") + what);
  return value;
}

const nlohmann::json& object(const nlohmann::json& value, const std::string& path,
                             const char* what) {
  if (!value.is_object()) throw invalid(path, std::string("expected ") + what);
  return value;
}

void groupsXml(const nlohmann::json& groups, const std::string& path, std::string& out) {
  for (const auto& [name, joints] : object(groups, path, "{group: [joint names]}").items()) {
    const std::string group_path = jsonPointerChild(path, name);
    out += "<group name=\"" + escaped(name) + "\">";
    for (std::size_t j = 0; j < list(joints, group_path, "joint names").size(); ++j) {
      out +=
          "<joint name=\"" + escaped(text(joints.at(j), jsonPointerChild(group_path, j))) + "\"/>";
    }
    out += "</group>";
  }
}

void toolsXml(const nlohmann::json& tools, const std::string& path, std::string& out) {
  for (std::size_t t = 0; t < list(tools, path, "tools").size(); ++t) {
    const std::string tool_path = jsonPointerChild(path, t);
    const nlohmann::json& tool = object(tools.at(t), tool_path, "a tool");
    rejectUnknownFields(tool, tool_path, {"name", "group", "link", "tcp"});
    out += "<tool name=\"" + escaped(text(member(tool, tool_path, "name"), tool_path + "/name")) +
           "\" group=\"" + escaped(text(member(tool, tool_path, "group"), tool_path + "/group")) +
           "\" link=\"" + escaped(text(member(tool, tool_path, "link"), tool_path + "/link")) +
           "\">";
    if (tool.contains("tcp")) {
      const std::string tcp_path = tool_path + "/tcp";
      const nlohmann::json& tcp = object(tool.at("tcp"), tcp_path, "{\"xyz\", \"rpy\"}");
      rejectUnknownFields(tcp, tcp_path, {"xyz", "rpy"});
      out += "<tcp";
      if (tcp.contains("xyz")) out += " xyz=\"" + vector3(tcp.at("xyz"), tcp_path + "/xyz") + "\"";
      if (tcp.contains("rpy")) out += " rpy=\"" + vector3(tcp.at("rpy"), tcp_path + "/rpy") + "\"";
      out += "/>";
    }
    out += "</tool>";
  }
}

void accelerationsXml(const nlohmann::json& accelerations, const std::string& path,
                      std::string& out) {
  for (const auto& [joint, limit] : object(accelerations, path, "{joint name: limit}").items()) {
    out += "<acceleration joint=\"" + escaped(joint) + "\" limit=\"" +
           number(limit, jsonPointerChild(path, joint)) + "\"/>";
  }
}

void spheresXml(const nlohmann::json& spheres, const std::string& path, std::string& out) {
  for (std::size_t s = 0; s < list(spheres, path, "sphere budgets").size(); ++s) {
    const std::string entry_path = jsonPointerChild(path, s);
    const nlohmann::json& entry = object(spheres.at(s), entry_path, "a sphere budget");
    rejectUnknownFields(entry, entry_path, {"link", "budget", "only_meets"});
    out += "<spheres link=\"" +
           escaped(text(member(entry, entry_path, "link"), entry_path + "/link")) + "\"";
    if (entry.contains("budget")) {
      const nlohmann::json& budget = entry.at("budget");
      if (!budget.is_number_integer() || budget.get<long long>() < 1) {
        throw invalid(entry_path + "/budget", "expected a positive integer");
      }
      out += " budget=\"" + std::to_string(budget.get<long long>()) + "\"";
    }
    if (entry.contains("only_meets")) {
      const std::string meets_path = entry_path + "/only_meets";
      std::string names;
      for (std::size_t m = 0; m < list(entry.at("only_meets"), meets_path, "link names").size();
           ++m) {
        if (m > 0) names += ' ';
        names += escaped(text(entry.at("only_meets").at(m), jsonPointerChild(meets_path, m)));
      }
      out += " only_meets=\"" + names + "\"";
    }
    out += "/>";
  }
}

void cablesXml(const nlohmann::json& cables, const std::string& path, std::string& out) {
  for (std::size_t c = 0; c < list(cables, path, "cables").size(); ++c) {
    const std::string cable_path = jsonPointerChild(path, c);
    const nlohmann::json& cable = object(cables.at(c), cable_path, "a cable");
    rejectUnknownFields(cable, cable_path,
                        {"name", "group", "model", "frame", "rest_length", "radius", "mass_per_m",
                         "bending_stiffness", "attach", "inputs"});
    out += "<cable";
    for (const char* key : {"name", "group", "model", "frame"}) {
      if (std::string_view(key) == "model" && !cable.contains(key)) continue;
      out += std::string(" ") + key + "=\"" +
             escaped(text(member(cable, cable_path, key), jsonPointerChild(cable_path, key))) +
             "\"";
    }
    for (const char* key : {"rest_length", "radius", "mass_per_m", "bending_stiffness"}) {
      if (std::string_view(key) == "bending_stiffness" && !cable.contains(key)) continue;
      out += std::string(" ") + key + "=\"" +
             number(member(cable, cable_path, key), jsonPointerChild(cable_path, key)) + "\"";
    }
    out += ">";
    const std::string attach_path = cable_path + "/attach";
    const nlohmann::json& attach =
        list(member(cable, cable_path, "attach"), attach_path, "two attachments");
    for (std::size_t a = 0; a < attach.size(); ++a) {
      const std::string a_path = jsonPointerChild(attach_path, a);
      const nlohmann::json& point = object(attach.at(a), a_path, "{\"link\", \"xyz\"}");
      rejectUnknownFields(point, a_path, {"link", "xyz"});
      out += "<attach link=\"" + escaped(text(member(point, a_path, "link"), a_path + "/link")) +
             "\" xyz=\"" + vector3(member(point, a_path, "xyz"), a_path + "/xyz") + "\"/>";
    }
    const std::string inputs_path = cable_path + "/inputs";
    const nlohmann::json& inputs =
        list(member(cable, cable_path, "inputs"), inputs_path, "joint names");
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      out += "<input joint=\"" + escaped(text(inputs.at(i), jsonPointerChild(inputs_path, i))) +
             "\"/>";
    }
    out += "</cable>";
  }
}

std::string document(const nlohmann::json& body, const char* key, std::size_t max_bytes) {
  const std::string path = std::string("/") + key;
  const std::string value = text(body.at(key), path);
  if (value.size() > max_bytes) {
    throw invalid(path, "larger than " + std::to_string(max_bytes) + " bytes");
  }
  return value;
}

}  // namespace

bool isMeshReference(const nlohmann::json& value) {
  if (!value.is_object() || value.size() != 1 || !value.contains("sha256") ||
      !value.at("sha256").is_string()) {
    return false;
  }
  const std::string& hex = value.at("sha256").get_ref<const std::string&>();
  return hex.size() == 64 && hex.find_first_not_of("0123456789abcdef") == std::string::npos;
}

std::string castBlockXml(const nlohmann::json& cast, const std::string& path) {
  object(cast, path,
         "an object with \"groups\", \"tools\", \"accelerations\", \"spheres\" or "
         "\"cables\"");
  rejectUnknownFields(cast, path, {"groups", "tools", "accelerations", "spheres", "cables"});
  std::string out = "<cast>";
  // In the order the loader needs: groups before the tools and cables that name them.
  if (cast.contains("groups")) groupsXml(cast.at("groups"), path + "/groups", out);
  if (cast.contains("tools")) toolsXml(cast.at("tools"), path + "/tools", out);
  if (cast.contains("accelerations")) {
    accelerationsXml(cast.at("accelerations"), path + "/accelerations", out);
  }
  if (cast.contains("spheres")) spheresXml(cast.at("spheres"), path + "/spheres", out);
  if (cast.contains("cables")) cablesXml(cast.at("cables"), path + "/cables", out);
  return out + "</cast>";
}

RobotUpload robotUploadFromJson(const nlohmann::json& body, const RobotUploadLimits& limits,
                                const KnownMesh& known) {
  if (!body.is_object()) throw invalid("", "expected an object with \"urdf\" and \"meshes\"");
  rejectUnknownFields(body, "", {"id", "urdf", "srdf", "meshes", "cast"});
  RobotUpload upload;
  if (body.contains("id")) {
    const std::string id = text(body.at("id"), "/id");
    const bool valid = id.size() <= 64 && id.find_first_not_of(
                                              "abcdefghijklmnopqrstuvwxyz"
                                              "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                              "0123456789_-") == std::string::npos;
    if (!valid) throw invalid("/id", "expected 1 to 64 letters, digits, '_' or '-'");
    upload.id = id;
  }
  if (!body.contains("urdf")) throw invalid("/urdf", "missing (the URDF's XML text)");
  upload.urdf = document(body, "urdf", limits.max_urdf_bytes);
  if (body.contains("srdf") && !body.at("srdf").is_null()) {
    upload.srdf = document(body, "srdf", limits.max_srdf_bytes);
  }
  if (body.contains("cast") && !body.at("cast").is_null()) {
    upload.cast = body.at("cast");
    upload.cast_xml = castBlockXml(upload.cast, "/cast");
  }
  if (!body.contains("meshes")) throw invalid("/meshes", "missing ({URI: mesh}, may be empty)");
  const nlohmann::json& meshes = object(body.at("meshes"), "/meshes", "{URI: mesh}");
  if (meshes.size() > limits.max_meshes) {
    throw invalid("/meshes", "more than " + std::to_string(limits.max_meshes) + " meshes");
  }
  geometry::ImportOptions import;
  import.limits = limits.per_mesh;
  import.isolation = limits.isolation;
  std::size_t total_triangles = 0;
  for (const auto& [uri, value] : meshes.items()) {
    const std::string mesh_path = jsonPointerChild("/meshes", uri);
    if (uri.empty()) throw invalid(mesh_path, "a mesh URI must not be empty");
    if (known && known(uri, value)) continue;
    if (isMeshReference(value)) {
      throw invalid(mesh_path, "no mesh of SHA-256 " + value.at("sha256").get<std::string>() +
                                   " is stored here: send the mesh itself");
    }
    import.isolation.termination =
        limits.isolation.termination || Termination::after(limits.import_time_limit_s);
    geometry::ImportedMesh imported = meshFromJson(value, mesh_path, uri, import);
    total_triangles += imported.mesh.triangleCount();
    if (total_triangles > limits.max_total_triangles) {
      throw ApiError(ErrorCode::kInvalidMesh, mesh_path,
                     "the meshes exceed " + std::to_string(limits.max_total_triangles) +
                         " triangles in total");
    }
    upload.meshes.push_back({uri, std::move(imported.mesh)});
  }
  return upload;
}

}  // namespace cast::api
