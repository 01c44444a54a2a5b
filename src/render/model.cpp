#include <prenav/io/config.hpp>
#include <prenav/render/model.hpp>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace prenav::render {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Triangulated, welded, smooth normals (60 deg creases keep wing edges sharp), node transforms
// applied, lines and points dropped: what the renderer draws. The file's own vertices are
// checked before any post-processing (welding would merge NaN points and lose them). With
// `excluded` (lower-case substrings), the node tree is walked here instead of flattened by
// assimp, so that node names count too: a node whose name matches is dropped with everything
// under it, a mesh whose name or material matches alone; `matched` says which entries did.
Mesh import_file(const std::string& path, float default_temperature,
                 const std::vector<std::string>& excluded = {},
                 std::vector<bool>* matched = nullptr) {
  Assimp::Importer importer;
  importer.SetPropertyFloat(AI_CONFIG_PP_GSN_MAX_SMOOTHING_ANGLE, 60.0f);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_LINE | aiPrimitiveType_POINT);
  const aiScene* raw = importer.ReadFile(path, 0);
  if (raw == nullptr || raw->mRootNode == nullptr) {
    throw std::runtime_error(
        fmt::format("cannot load model '{}': {}", path, importer.GetErrorString()));
  }
  for (unsigned m = 0; m < raw->mNumMeshes; ++m) {
    const aiMesh* am = raw->mMeshes[m];
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& p = am->mVertices[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        throw std::runtime_error(
            fmt::format("model '{}': vertex {} of mesh '{}' is not a finite point (file units)",
                        path, i, am->mName.C_Str()));
      }
    }
  }
  const bool walk = !excluded.empty();
  const unsigned flags = aiProcess_Triangulate | aiProcess_GenSmoothNormals |
                         aiProcess_JoinIdenticalVertices | aiProcess_SortByPType |
                         (walk ? 0u : static_cast<unsigned>(aiProcess_PreTransformVertices));
  const aiScene* scene = importer.ApplyPostProcessing(flags);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw std::runtime_error(
        fmt::format("cannot load model '{}': {}", path, importer.GetErrorString()));
  }
  const auto material_of = [&](const aiMesh* am) -> std::string {
    if (scene->mMaterials == nullptr || am->mMaterialIndex >= scene->mNumMaterials) return "";
    aiString name;
    scene->mMaterials[am->mMaterialIndex]->Get(AI_MATKEY_NAME, name);
    return std::string(name.C_Str());
  };
  const auto match = [&](const std::string& text) {
    const std::string t = lower(text);
    bool any = false;
    for (std::size_t k = 0; k < excluded.size(); ++k) {
      if (t.find(excluded[k]) != std::string::npos) {
        any = true;
        if (matched != nullptr) (*matched)[k] = true;
      }
    }
    return any;
  };
  Mesh mesh;
  // One mesh instance (its vertices through `to_file`, the node's transform) as one part.
  const auto add = [&](const aiMesh* am, const aiMatrix4x4& to_file, const std::string& name) {
    if ((am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) return;
    aiMatrix3x3 normal_to_file(to_file);
    normal_to_file.Inverse().Transpose();
    const auto base = static_cast<std::uint32_t>(mesh.positions_L.size());
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D p = to_file * am->mVertices[i];
      mesh.positions_L.emplace_back(p.x, p.y, p.z);
      if (am->HasNormals()) {
        const aiVector3D n = normal_to_file * am->mNormals[i];
        mesh.normals_L.emplace_back(n.x, n.y, n.z);
      } else {
        mesh.normals_L.emplace_back(0.0f, 0.0f, 0.0f);
      }
    }
    MeshPart part;
    part.name = name;
    part.material = material_of(am);
    part.first_index = static_cast<std::uint32_t>(mesh.indices.size());
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k) mesh.indices.push_back(base + face.mIndices[k]);
    }
    part.index_count = static_cast<std::uint32_t>(mesh.indices.size()) - part.first_index;
    if (part.index_count > 0) mesh.parts.push_back(part);
  };
  if (!walk) {  // assimp flattened the tree: every mesh in file coordinates already
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
      add(scene->mMeshes[m], aiMatrix4x4(), scene->mMeshes[m]->mName.C_Str());
    }
  } else {
    const std::function<void(const aiNode*, const aiMatrix4x4&, const std::string&)> visit =
        [&](const aiNode* node, const aiMatrix4x4& parent, const std::string& path_names) {
          const std::string here = path_names + "/" + node->mName.C_Str();
          if (match(node->mName.C_Str())) return;
          const aiMatrix4x4 to_file = parent * node->mTransformation;
          for (unsigned k = 0; k < node->mNumMeshes; ++k) {
            const aiMesh* am = scene->mMeshes[node->mMeshes[k]];
            if (match(std::string(am->mName.C_Str()) + " " + material_of(am))) continue;
            add(am, to_file, here + "/" + am->mName.C_Str());
          }
          for (unsigned c = 0; c < node->mNumChildren; ++c)
            visit(node->mChildren[c], to_file, here);
        };
    visit(scene->mRootNode, aiMatrix4x4(), "");
  }
  if (mesh.indices.empty()) {
    throw std::runtime_error(fmt::format("model '{}' has no triangles{}", path,
                                         walk ? " (after the sidecar's exclude)" : ""));
  }
  for (std::uint32_t i : mesh.indices) {
    if (i >= mesh.positions_L.size()) {
      throw std::runtime_error(fmt::format("model '{}': a face refers to a missing vertex", path));
    }
  }
  mesh.temperature.assign(mesh.positions_L.size(), default_temperature);
  return mesh;
}

Eigen::Matrix3f parse_axes(const io::ConfigNode& node) {
  const std::string text = node.get_string("axes_L");
  std::istringstream in(text);
  std::string word;
  Eigen::Matrix3f A = Eigen::Matrix3f::Zero();
  int row = 0;
  bool used[3] = {false, false, false};
  while (in >> word) {
    float sign = 1.0f;
    std::string w = lower(word);
    if (!w.empty() && (w[0] == '-' || w[0] == '+')) {
      sign = w[0] == '-' ? -1.0f : 1.0f;
      w = w.substr(1);
    }
    if (row >= 3 || w.size() != 1 || w[0] < 'x' || w[0] > 'z' || used[w[0] - 'x']) {
      node.fail("axes_L",
                "must name each file axis once, signed, e.g. \"-x y -z\"; got \"" + text + "\"");
    }
    used[w[0] - 'x'] = true;
    A(row++, w[0] - 'x') = sign;
  }
  if (row != 3)
    node.fail("axes_L", "needs three signed axes, e.g. \"-x y -z\"; got \"" + text + "\"");
  return A;
}

}  // namespace

Eigen::AlignedBox3f Mesh::bounds_L() const {
  Eigen::AlignedBox3f box;
  for (const auto& p : positions_L) box.extend(p);
  return box;
}

Eigen::AlignedBox3f Mesh::bounds_L_excluding(const std::vector<std::string>& excluded) const {
  Eigen::AlignedBox3f box;
  for (const MeshPart& part : parts) {
    const std::string material = lower(part.material);
    const bool skip = std::any_of(excluded.begin(), excluded.end(), [&](const std::string& e) {
      return material.find(lower(e)) != std::string::npos;
    });
    if (skip) continue;
    for (std::uint32_t i = part.first_index; i < part.first_index + part.index_count; ++i) {
      box.extend(positions_L[indices[i]]);
    }
  }
  return box;
}

Mesh load_model_file_raw(const std::string& model_path, float default_temperature) {
  return import_file(model_path, default_temperature);
}

// The sidecar of a sidecar-or-model path.
static fs::path sidecar_of(const std::string& sidecar_yaml_or_model_path) {
  fs::path sidecar = sidecar_yaml_or_model_path;
  const std::string ext = lower(sidecar.extension().string());
  if (ext != ".yaml" && ext != ".yml") {
    sidecar.replace_extension(".yaml");
    if (!fs::exists(sidecar)) {
      throw std::runtime_error(
          fmt::format("model '{}' has no sidecar '{}' giving its axes, units and origin (see "
                      "prenav/render/model.hpp)",
                      sidecar_yaml_or_model_path, sidecar.string()));
    }
  }
  return sidecar;
}

std::string ModelFormation::missing() const {
  std::string m;
  for (const auto& [given, key] :
       {std::pair<bool, const char*>{boom_pivot_L_m.has_value(), "boom_pivot_L_m"},
        {boom_length_m.has_value(), "boom_length_m"},
        {boom_elevation_deg.has_value(), "boom_elevation_deg"}}) {
    if (!given) m += (m.empty() ? "" : ", ") + std::string(key);
  }
  return m;
}

ModelFormation read_model_formation(const std::string& sidecar_yaml_or_model_path) {
  const io::ConfigNode node =
      io::ConfigNode::load_file(sidecar_of(sidecar_yaml_or_model_path).string());
  ModelFormation f;
  if (node.has("boom_pivot_L_m")) f.boom_pivot_L_m = node.get_vec3("boom_pivot_L_m");
  if (node.has("boom_length_m")) f.boom_length_m = node.get_positive("boom_length_m");
  if (node.has("boom_elevation_deg")) {
    f.boom_elevation_deg = node.get_in_range("boom_elevation_deg", 0.0, 90.0);
  }
  return f;  // the other keys are load_model's
}

Mesh load_model(const std::string& sidecar_yaml_or_model_path) {
  const fs::path sidecar = sidecar_of(sidecar_yaml_or_model_path);
  const io::ConfigNode node = io::ConfigNode::load_file(sidecar.string());
  fs::path model = node.get_string("model");
  if (model.is_relative()) model = sidecar.parent_path() / model;
  if (!fs::exists(model)) node.fail("model", "no such file '" + model.string() + "'");
  const float scale = static_cast<float>(node.get_positive("metres_per_unit"));
  const Eigen::Matrix3f A = parse_axes(node);
  const bool has_origin = node.has("origin_file");
  const bool has_rule = node.has("origin_rule");
  if (has_origin == has_rule) {
    node.fail(has_origin ? "origin_rule" : "origin_file",
              "give exactly one of origin_file (a point in file units) and origin_rule");
  }
  Eigen::Vector3f origin_file = Eigen::Vector3f::Zero();
  if (has_origin) origin_file = node.get_vec3("origin_file").cast<float>();
  const bool forward_most =
      has_rule && node.get_choice("origin_rule", {"forward_most_vertex"}) == "forward_most_vertex";
  node.get_string_or("reference_point", "");
  const bool closed_outward = node.get_bool_or("closed_outward", false);
  const double wing_bend_m = node.get_in_range_or("wing_tip_deflection_m", -10.0, 10.0, 0.0);
  std::vector<std::string> excluded;
  if (node.has("exclude")) {
    for (const std::string& x : node.get_string_list("exclude")) excluded.push_back(lower(x));
  }
  std::vector<std::string> articulated;
  if (node.has("articulated")) {
    for (const std::string& a : node.get_string_list("articulated"))
      articulated.push_back(lower(a));
  }

  float default_temperature = 0.5f;
  std::vector<std::pair<std::string, float>> materials;
  struct Box {
    Eigen::AlignedBox3f box;
    float value;
  };
  std::vector<Box> boxes;
  if (node.has("temperature")) {
    const io::ConfigNode t = node.child("temperature");
    default_temperature =
        static_cast<float>(t.get_in_range_or("default", 0.0, 1.0, default_temperature));
    if (t.has("materials")) {
      const io::ConfigNode m = t.child("materials");
      for (const std::string& key : m.keys()) {
        materials.emplace_back(lower(key), static_cast<float>(m.get_in_range(key, 0, 1)));
      }
      m.finish();
    }
    if (t.has("boxes")) {
      const io::ConfigNode b = t.child("boxes");
      for (const std::string& key : b.keys()) {
        const io::ConfigNode one = b.child(key);
        Box box{Eigen::AlignedBox3f(one.get_vec3("min").cast<float>(),
                                    one.get_vec3("max").cast<float>()),
                static_cast<float>(one.get_in_range("value", 0, 1))};
        if (box.box.isEmpty()) one.fail("max", "must be >= min on every axis");
        boxes.push_back(box);
        one.finish();
      }
      b.finish();
    }
    t.finish();
  }
  std::optional<Eigen::Vector3f> pivot;
  if (node.has("rotation_pivot_L_m")) pivot = node.get_vec3("rotation_pivot_L_m").cast<float>();
  node.get_vec3_or("boom_pivot_L_m", Eigen::Vector3d::Zero());  // read_model_formation
  node.get_positive_or("boom_length_m", 1.0);
  node.get_in_range_or("boom_elevation_deg", 0.0, 90.0, 0.0);
  node.finish();

  // Every failure to read the file is the sidecar's model key's (the file it names).
  Mesh mesh;
  std::vector<bool> matched(excluded.size(), false);
  try {
    mesh = import_file(model.string(), default_temperature, excluded, &matched);
  } catch (const std::exception& e) {
    const bool emptied =
        std::string(e.what()).find("after the sidecar's exclude") != std::string::npos;
    node.fail(emptied ? "exclude" : "model", e.what());
  }
  for (std::size_t k = 0; k < excluded.size(); ++k) {
    // A misspelt entry would otherwise leave the part drawn.
    if (!matched[k])
      node.fail("exclude", "'" + excluded[k] + "' matches no node, mesh or material");
  }
  for (std::size_t i = 0; i < mesh.positions_L.size(); ++i) {
    const Eigen::Vector3f p = A * (scale * (mesh.positions_L[i] - origin_file));
    // A vertex that is not finite, or farther from the origin than any aircraft is long,
    // is a broken file (or a wrong metres_per_unit): refused rather than drawn.
    if (!p.allFinite() || p.norm() > kMaxModelExtent_m) {
      node.fail("model", fmt::format("'{}': vertex {} is at ({}, {}, {}) m in the lead frame, "
                                     "{} (metres_per_unit {})",
                                     model.string(), i, p.x(), p.y(), p.z(),
                                     p.allFinite() ? fmt::format("beyond {} m of the origin",
                                                                 kMaxModelExtent_m)
                                                   : std::string("not a finite point"),
                                     scale));
    }
    mesh.positions_L[i] = p;
    const Eigen::Vector3f n = A * mesh.normals_L[i];
    mesh.normals_L[i] = n.allFinite() && n.norm() > 0.0f ? n.normalized() : Eigen::Vector3f::Zero();
  }
  if (A.determinant() < 0.0f) {  // a mirroring axis map turns the winding over
    for (std::size_t i = 0; i + 2 < mesh.indices.size(); i += 3) {
      std::swap(mesh.indices[i + 1], mesh.indices[i + 2]);
    }
  }
  mesh.closed_outward = closed_outward;
  if (forward_most) {
    Eigen::Vector3f tip(-std::numeric_limits<float>::infinity(), 0, 0);
    for (const auto& p : mesh.positions_L) {
      if (p.x() > tip.x()) tip = p;
    }
    for (auto& p : mesh.positions_L) p -= tip;
  }
  // Longest matching material key wins, so "engine_exhaust" beats "engine".
  for (const MeshPart& part : mesh.parts) {
    const std::string material = lower(part.material);
    std::size_t best = 0;
    float value = default_temperature;
    for (const auto& [key, v] : materials) {
      if (key.size() > best && material.find(key) != std::string::npos) {
        best = key.size();
        value = v;
      }
    }
    if (best == 0) continue;
    for (std::uint32_t i = part.first_index; i < part.first_index + part.index_count; ++i) {
      mesh.temperature[mesh.indices[i]] = value;
    }
  }
  for (const Box& box : boxes) {
    for (std::size_t i = 0; i < mesh.positions_L.size(); ++i) {
      if (box.box.contains(mesh.positions_L[i])) mesh.temperature[i] = box.value;
    }
  }
  assign_temperature_groups(mesh);
  if (wing_bend_m != 0.0) bend_wings(mesh, wing_bend_m);
  // The search's rotation pivot: the sidecar's, else the middle of the airframe's bounds.
  mesh.rotation_pivot_L_m = pivot ? *pivot : mesh.bounds_L().center();
  for (const MeshPart& part : mesh.parts) {
    const std::string n = lower(part.name + " " + part.material);
    const bool moves =
        std::any_of(articulated.begin(), articulated.end(),
                    [&](const std::string& a) { return n.find(a) != std::string::npos; });
    if (!moves) continue;
    for (std::uint32_t i = part.first_index; i < part.first_index + part.index_count; ++i) {
      mesh.group[mesh.indices[i]] = kArticulatedGroup;
    }
  }
  return mesh;
}

void assign_temperature_groups(Mesh& mesh) {
  mesh.group.resize(mesh.temperature.size());
  for (std::size_t i = 0; i < mesh.temperature.size(); ++i) {
    mesh.group[i] = temperature_group(mesh.temperature[i]);
  }
}

std::vector<float> wing_span_weights(const Mesh& mesh) {
  std::vector<bool> wing(mesh.positions_L.size(), false);
  for (const MeshPart& p : mesh.parts) {
    const std::string n = lower(p.name + " " + p.material);
    bool is_wing = false;
    for (const char* w : {"wing", "nacelle", "pylon", "inlet", "exhaust", "engine"}) {
      is_wing = is_wing || n.find(w) != std::string::npos;
    }
    if (!is_wing) continue;
    for (std::uint32_t i = p.first_index; i < p.first_index + p.index_count; ++i) {
      wing[mesh.indices[i]] = true;
    }
  }
  float tip = 0.0f;
  for (std::size_t v = 0; v < wing.size(); ++v) {
    if (wing[v]) tip = std::max(tip, std::abs(mesh.positions_L[v].y()));
  }
  constexpr float kRoot = 2.0f;
  std::vector<float> w(wing.size(), 0.0f);
  if (tip > kRoot) {
    for (std::size_t v = 0; v < wing.size(); ++v) {
      const float y = std::abs(mesh.positions_L[v].y());
      if (wing[v] && y > kRoot) w[v] = std::pow((y - kRoot) / (tip - kRoot), 2.0f);
    }
  }
  return w;
}

Eigen::Vector3f wing_span_L_m(const Mesh& mesh) {
  const std::vector<float> w = wing_span_weights(mesh);
  float tip = 0.0f, aft = 0.0f;
  bool any = false;
  for (std::size_t v = 0; v < w.size(); ++v) {
    if (!(w[v] > 0.0f)) continue;
    const Eigen::Vector3f& p = mesh.positions_L[v];
    tip = std::max(tip, std::abs(p.y()));
    aft = any ? std::min(aft, p.x()) : p.x();
    any = true;
  }
  return {2.0f, any ? tip : 0.0f, aft};
}

void bend_wings(Mesh& mesh, double tip_deflection_m) {
  const std::vector<float> w = wing_span_weights(mesh);
  for (std::size_t v = 0; v < w.size(); ++v) {
    mesh.positions_L[v].z() -= static_cast<float>(tip_deflection_m) * w[v];  // z down: tips up
  }
}

}  // namespace prenav::render
