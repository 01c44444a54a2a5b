#pragma once
// Triangle meshes of the lead aircraft, in the lead body frame L (x forward, y right, z down,
// metres, origin at the sidecar's reference point), with a per-vertex IR temperature.
//
// A model is named by a small YAML sidecar (or passed directly; then it must sit beside a
// same-named .yaml). Sidecar keys:
//   model: kc135r.obj          # model file, relative to the sidecar's folder (or absolute);
//                              # any format assimp reads (OBJ, glTF/GLB, AC3D, ...)
//   metres_per_unit: 1.0       # file units -> metres (0.3048 for feet)
//   axes_L: "-x y -z"          # lead axes x_L, y_L, z_L as signed file axes (a signed
//                              # permutation; here file X points aft and Z up)
//   origin_file: [0, 0, 0]     # the reference point in file coordinates and units ...
//   origin_rule: forward_most_vertex   # ... or a rule finding it: the vertex furthest
//                              # forward (the nose tip of a fuselage), exclusive with the above
//   reference_point: "..."     # optional words saying what the origin is
//   closed_outward: true       # optional (default false): every part is closed and wound
//                              # counter-clockwise seen from outside, so back faces may be
//                              # culled (twice the speed on a software rasteriser)
//   wing_tip_deflection_m: 0.8 # optional: the wings' in-flight (1 g) bend, up at the tips,
//                              # applied to the file's (jig) shape (bend_wings below)
//   articulated: [boom, ruddevator]   # optional: parts (name or material substrings) that
//                              # move on the real aircraft (the boom about its pivot, control
//                              # surfaces): their vertices get kArticulatedGroup, which the
//                              # direct image update leaves out of its fit
//   exclude: [drag_chute, gear] # optional: parts (name or material substrings) the real
//                              # aircraft hides in flight; dropped at load (each entry must
//                              # match a part)
//   rotation_pivot_L_m: [-20, 0, 0]   # optional: the image search's rotation pivot (its
//                              # attitude steps turn about it); default the middle of the
//                              # model's bounds
//   boom_pivot_L_m: [-30, 0, 1.8]     # optional: the tanker's refuelling boom (the
//   boom_length_m: 12.0        # formation's contact and pre-contact positions follow from
//   boom_elevation_deg: 30     # it; a scenario's formation.geometry overrides each)
//   temperature:               # optional IR emission 0..1 (see batch_renderer.hpp)
//     default: 0.5             #   for every vertex not matched below
//     materials: {exhaust: 1.0, nacelle: 0.72}   # material-name substring -> temperature
//                              #   (case-insensitive; the longest matching key wins)
//     boxes:                   #   named lead-frame boxes overriding the above (for a
//       engine_1: {min: [..], max: [..], value: 0.9}   # third-party model whose materials
//                              #   mean nothing)
// p_L = A * metres_per_unit * (p_file - origin_file), A the signed permutation of axes_L.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace prenav::render {

/// A contiguous run of triangles from one mesh of the file (an OBJ object, glTF primitive...).
struct MeshPart {
  std::string name;               // the file's mesh name (may be empty)
  std::string material;           // the file's material name (may be empty)
  std::uint32_t first_index = 0;  // into Mesh::indices
  std::uint32_t index_count = 0;
};

struct Mesh {
  std::vector<Eigen::Vector3f> positions_L;  // lead-frame metres
  std::vector<Eigen::Vector3f> normals_L;    // unit, lead frame (smooth within 60 deg creases)
  std::vector<float> temperature;            // per-vertex IR emission 0..1
  // Per-vertex temperature group (temperature_group()): the classes of parts whose IR
  // brightness varies together (airframe, warm engine parts, exhaust); the direct image
  // update fits one gain per group.
  std::vector<std::uint8_t> group;
  std::vector<std::uint32_t> indices;  // triangles, 3 per face
  std::vector<MeshPart> parts;
  bool closed_outward = false;  // closed, counter-clockwise from outside: back faces cullable
  // The image search's rotation pivot (the sidecar's rotation_pivot_L_m, else the middle of
  // the bounds): attitude steps about it move the silhouette least.
  Eigen::Vector3f rotation_pivot_L_m = Eigen::Vector3f::Zero();

  std::size_t triangle_count() const { return indices.size() / 3; }
  Eigen::AlignedBox3f bounds_L() const;
  /// Bounds of the vertices used by the parts whose material contains none of `excluded`.
  Eigen::AlignedBox3f bounds_L_excluding(const std::vector<std::string>& excluded) const;
};

/// A vertex farther than this from the model's origin is a broken file (the largest aircraft
/// is under 90 m long): load_model refuses it.
inline constexpr float kMaxModelExtent_m = 1000.0f;

/// The boom keys of a model's sidecar (absent ones empty): the formation geometry a tanker
/// brings with it (dynamics/formation.hpp takes them where the scenario gives none).
struct ModelFormation {
  std::optional<Eigen::Vector3d> boom_pivot_L_m;
  std::optional<double> boom_length_m;
  std::optional<double> boom_elevation_deg;
  /// The boom keys the sidecar lacks ("" when it has all three), e.g. "boom_length_m,
  /// boom_elevation_deg": where the formation must come from the model, a model without its
  /// boom is refused rather than given another tanker's.
  std::string missing() const;
};
ModelFormation read_model_formation(const std::string& sidecar_yaml_or_model_path);

/// The temperature group of an emission: 0 the airframe (< 0.6), 1 warm engine parts (< 0.8),
/// 2 the exhaust; group 3 (kArticulatedGroup) is for the sidecar's articulated parts.
inline constexpr std::uint8_t kArticulatedGroup = 3;
inline std::uint8_t temperature_group(float t) {
  return static_cast<std::uint8_t>(t < 0.6f ? 0 : (t < 0.8f ? 1 : 2));
}
/// Mesh::group from Mesh::temperature.
void assign_temperature_groups(Mesh& mesh);

/// The wing-bending profile per vertex: 0 inboard of the wing root (2 m from the centreline:
/// the fuselage's half width), ((|y| - root) / (tip - root))^2 outboard, on the parts whose
/// name or material says wing, nacelle, pylon, inlet, exhaust or engine (what the wing
/// carries); 0 elsewhere.
std::vector<float> wing_span_weights(const Mesh& mesh);
/// The wing's span as wing_span_weights() sees it: [root (2 m), tip (the largest |y_L| of a
/// wing vertex), the x_L of the wing's aftmost vertex]; tip 0 when the mesh has no wing.
Eigen::Vector3f wing_span_L_m(const Mesh& mesh);
/// Bend the wings up by tip_deflection_m at the tips along wing_span_weights (z_L down).
void bend_wings(Mesh& mesh, double tip_deflection_m);

/// Load a model through its sidecar (path ending .yaml/.yml) or a model file with a sidecar
/// beside it. Throws io::ConfigError for a bad sidecar and for a model file that cannot be
/// used (unreadable, not convertible, no triangles, a vertex not finite or beyond
/// kMaxModelExtent_m), naming the sidecar's `model` key; std::runtime_error when a model file
/// has no sidecar.
Mesh load_model(const std::string& sidecar_yaml_or_model_path);

/// Triangulated, welded, with smooth normals, every node transform applied: the raw mesh in
/// file coordinates (for tests and tools). Temperatures are all `default_temperature`.
Mesh load_model_file_raw(const std::string& model_path, float default_temperature = 0.5f);

}  // namespace prenav::render
