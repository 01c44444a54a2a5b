// Model loading: the shipped asset's dimensions, the sidecar's axes/units/origin mapping on
// OBJ, glTF and AC3D, sidecar errors, and the third-party FlightGear KC-135 when present.
#include <prenav/io/config.hpp>
#include <prenav/render/model.hpp>

#include <gtest/gtest.h>

#include "render/test_support.hpp"
#include <filesystem>
#include <fstream>
#include <string>

namespace prenav::render {
namespace {

namespace fs = std::filesystem;

// Published KC-135R figures; the asset must match them within 1 % (the issue's tolerance).
constexpr double kLength_m = 41.53, kSpan_m = 39.88, kHeight_m = 12.70;
// The published height is measured from the ground with the gear down; the generator puts
// that static ground line 3.75 m below the fuselage centreline (z_L = +3.75), as
// scripts/make_tanker_model.py states (GROUND_BELOW_CENTRELINE_M).
constexpr double kGroundZ_L_m = 3.75;

TEST(Model, ShippedTankerHasThePublishedDimensions) {
  const Mesh m = load_model(test::asset_sidecar());
  EXPECT_GE(m.triangle_count(), 2000u);
  EXPECT_LE(m.triangle_count(), 20000u);
  // The lowered boom hangs below and aft of the airframe: dimensions are of the airframe.
  const Eigen::AlignedBox3f air = m.bounds_L_excluding({"boom"});
  const Eigen::Vector3f ext = air.sizes();
  EXPECT_NEAR(ext.x(), kLength_m, 0.01 * kLength_m);
  EXPECT_NEAR(ext.y(), kSpan_m, 0.01 * kSpan_m);
  EXPECT_NEAR(kGroundZ_L_m - air.min().z(), kHeight_m, 0.01 * kHeight_m);  // fin tip up (-z)
  // Lead frame: origin at the nose tip (the forward-most point), on the centreline, the fin
  // up (negative z), symmetric in y.
  EXPECT_NEAR(air.max().x(), 0.0f, 1e-3f);
  EXPECT_NEAR(air.min().y(), -air.max().y(), 1e-3f);
  EXPECT_LT(air.min().z(), -8.0f);
  // The boom goes aft and down from under the tail.
  const Eigen::AlignedBox3f all = m.bounds_L();
  EXPECT_LT(all.min().x(), air.min().x() - 3.0f);
  EXPECT_GT(all.max().z(), 5.0f);  // 11.8 m at 30 deg: tip ~5.9 m below the hinge (z_L ~ 0)
  // Temperatures from the sidecar: exhaust hottest, airframe warm.
  float hottest = 0.0f, coldest = 1.0f;
  for (float t : m.temperature) {
    hottest = std::max(hottest, t);
    coldest = std::min(coldest, t);
  }
  EXPECT_FLOAT_EQ(hottest, 1.0f);
  EXPECT_FLOAT_EQ(coldest, 0.45f);
  for (const auto& n : m.normals_L) EXPECT_NEAR(n.norm(), 1.0f, 1e-4f);
}

class SidecarFormats : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("prenav_model_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
  }
  // Tetrahedron in file units (feet), file axes: X right, Y up, Z aft, origin 10 ft ahead
  // of the reference point: vertices (0,0,0) (1,0,0) (0,2,0) (0,0,3).
  std::string sidecar(const std::string& model) const {
    return "model: " + model +
           "\nmetres_per_unit: 0.3048\naxes_L: \"-z x -y\"\norigin_file: [0, 0, -10]\n"
           "temperature:\n  default: 0.4\n  materials: {hot: 0.9}\n";
  }
  void expect_tetra(const Mesh& m, float hot) const {
    ASSERT_EQ(m.triangle_count(), 4u);
    // p_L = A * 0.3048 * (p - [0 0 -10]), A: x_L = -Z, y_L = X, z_L = -Y
    const Eigen::AlignedBox3f b = m.bounds_L();
    EXPECT_NEAR(b.min().x(), -0.3048f * 13.0f, 1e-5f);  // Z = 3 -> x_L = -(3 + 10) ft
    EXPECT_NEAR(b.max().x(), -0.3048f * 10.0f, 1e-5f);
    EXPECT_NEAR(b.min().y(), 0.0f, 1e-6f);
    EXPECT_NEAR(b.max().y(), 0.3048f, 1e-6f);
    EXPECT_NEAR(b.min().z(), -0.3048f * 2.0f, 1e-5f);
    EXPECT_NEAR(b.max().z(), 0.0f, 1e-6f);
    for (float t : m.temperature) EXPECT_FLOAT_EQ(t, hot);
  }
  fs::path dir_;
};

TEST_F(SidecarFormats, Obj) {
  write("t.mtl", "newmtl hot_metal\nKd 1 1 1\n");
  write("t.obj",
        "mtllib t.mtl\no tetra\nusemtl hot_metal\nv 0 0 0\nv 1 0 0\nv 0 2 0\nv 0 0 3\n"
        "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  write("t.yaml", sidecar("t.obj"));
  expect_tetra(load_model((dir_ / "t.yaml").string()), 0.9f);
  expect_tetra(load_model((dir_ / "t.obj").string()), 0.9f);  // sidecar found beside it
}

TEST_F(SidecarFormats, Gltf) {
  // 4 float3 positions (48 bytes) then 12 uint16 indices (24 bytes), base64 in a data URI.
  std::string bin;
  auto put_f = [&](float f) { bin.append(reinterpret_cast<const char*>(&f), 4); };
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 2.f, 0.f, 0.f, 0.f, 3.f}) put_f(v);
  for (std::uint16_t i : {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}) {
    bin.append(reinterpret_cast<const char*>(&i), 2);
  }
  static const char* kB64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string b64;
  for (std::size_t i = 0; i < bin.size(); i += 3) {
    const auto c = [&](std::size_t k) {
      return k < bin.size() ? static_cast<unsigned char>(bin[k]) : 0u;
    };
    const unsigned v = (c(i) << 16) | (c(i + 1) << 8) | c(i + 2);
    b64 += kB64[(v >> 18) & 63];
    b64 += kB64[(v >> 12) & 63];
    b64 += i + 1 < bin.size() ? kB64[(v >> 6) & 63] : '=';
    b64 += i + 2 < bin.size() ? kB64[v & 63] : '=';
  }
  write("t.gltf", R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
    "nodes":[{"mesh":0}],"materials":[{"name":"hot_paint"}],
    "meshes":[{"name":"tetra","primitives":[{"attributes":{"POSITION":0},"indices":1,"material":0}]}],
    "buffers":[{"byteLength":72,"uri":"data:application/octet-stream;base64,)" +
                      b64 + R"("}],
    "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},
                   {"buffer":0,"byteOffset":48,"byteLength":24}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3",
                  "min":[0,0,0],"max":[1,2,3]},
                 {"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}]})");
  write("t.yaml", sidecar("t.gltf"));
  expect_tetra(load_model((dir_ / "t.yaml").string()), 0.9f);
}

TEST_F(SidecarFormats, Ac3d) {
  write("t.ac",
        "AC3Db\n"
        "MATERIAL \"hot_skin\" rgb 1 1 1  amb 0.2 0.2 0.2  emis 0 0 0  spec 0 0 0  shi 0  trans 0\n"
        "OBJECT world\nkids 1\nOBJECT poly\nname \"tetra\"\nnumvert 4\n0 0 0\n1 0 0\n0 2 0\n"
        "0 0 3\nnumsurf 4\n"
        "SURF 0x10\nmat 0\nrefs 3\n0 0 0\n2 0 0\n1 0 0\n"
        "SURF 0x10\nmat 0\nrefs 3\n0 0 0\n1 0 0\n3 0 0\n"
        "SURF 0x10\nmat 0\nrefs 3\n0 0 0\n3 0 0\n2 0 0\n"
        "SURF 0x10\nmat 0\nrefs 3\n1 0 0\n2 0 0\n3 0 0\n"
        "kids 0\n");
  write("t.yaml", sidecar("t.ac"));
  expect_tetra(load_model((dir_ / "t.yaml").string()), 0.9f);
}

TEST_F(SidecarFormats, BadSidecarsAreConfigErrors) {
  write("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  write("a.yaml", "model: t.obj\nmetres_per_unit: 1\naxes_L: \"x x z\"\norigin_file: [0,0,0]\n");
  EXPECT_THROW(load_model((dir_ / "a.yaml").string()), io::ConfigError);  // axis twice
  write("b.yaml", "model: t.obj\nmetres_per_unit: 1\naxes_L: \"x y z\"\norigin_fil: [0,0,0]\n");
  EXPECT_THROW(load_model((dir_ / "b.yaml").string()), io::ConfigError);  // typo, no origin
  write("c.yaml", "model: none.obj\nmetres_per_unit: 1\naxes_L: \"x y z\"\norigin_file: [0,0,0]\n");
  EXPECT_THROW(load_model((dir_ / "c.yaml").string()), io::ConfigError);  // missing file
  write("d.yaml", "model: t.obj\nmetres_per_unit: -1\naxes_L: \"x y z\"\norigin_file: [0,0,0]\n");
  EXPECT_THROW(load_model((dir_ / "d.yaml").string()), io::ConfigError);  // negative scale
  write("e.yaml",
        "model: t.obj\nmetres_per_unit: 1\naxes_L: \"x y z\"\norigin_file: [0,0,0]\nextra: 1\n");
  EXPECT_THROW(load_model((dir_ / "e.yaml").string()), io::ConfigError);    // unknown key
  EXPECT_THROW(load_model((dir_ / "t.obj").string()), std::runtime_error);  // no sidecar
}

// Issue 14: broken geometry is refused at load, naming the sidecar's model key (it ran before,
// applying no update and "succeeding").
TEST_F(SidecarFormats, NonFiniteOrAbsurdGeometryIsRefusedNamingTheModelKey) {
  const std::string side =
      "model: t.obj\nmetres_per_unit: 1\naxes_L: \"x y z\"\n"
      "origin_file: [0,0,0]\n";
  const auto refused = [&](const std::string& obj, const std::string& what) {
    write("t.obj", obj);
    write("t.yaml", side);
    try {
      load_model((dir_ / "t.yaml").string());
      ADD_FAILURE() << "accepted: " << obj;
    } catch (const io::ConfigError& e) {
      EXPECT_EQ(e.key(), "model") << e.what();
      EXPECT_EQ(e.line(), 1) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  refused("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "not a finite point");
  refused("v nan nan nan\nv nan nan nan\nv nan nan nan\nf 1 2 3\n", "not a finite point");
  refused("v 0 0 0\nv 1e30 0 0\nv 0 1 0\nf 1 2 3\n", "beyond 1000 m");
  refused("", "");           // an empty file: assimp's reason, under the model key
  refused("v 0 0 0\n", "");  // no triangles
  // 999 m from the origin is still a (very large) aircraft.
  write("t.obj", "v 0 0 0\nv 999 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_NO_THROW(load_model((dir_ / "t.yaml").string()));
}

TEST_F(SidecarFormats, ExcludedPartsAreDroppedAndAMisspeltOneIsAnError) {
  // Two tetrahedra, the second a "drag_chute" 10 units aft (file +Z): excluded, the model is
  // the first alone, its bounds and the default pivot (their middle) with it.
  write("t.obj",
        "o body\nv 0 0 0\nv 1 0 0\nv 0 2 0\nv 0 0 3\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
        "o drag_chute\nv 0 0 10\nv 1 0 10\nv 0 2 10\nv 0 0 13\n"
        "f 5 7 6\nf 5 6 8\nf 5 8 7\nf 6 7 8\n");
  write("t.yaml", sidecar("t.obj") + "exclude: [Drag_Chute]\n");
  const Mesh m = load_model((dir_ / "t.yaml").string());
  expect_tetra(m, 0.4f);
  EXPECT_EQ(m.parts.size(), 1u);
  // The same vertices as the body alone in a file of its own (the chute's are gone too).
  write("b.obj",
        "o body\nv 0 0 0\nv 1 0 0\nv 0 2 0\nv 0 0 3\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  write("b.yaml", sidecar("b.obj"));
  EXPECT_EQ(m.positions_L.size(), load_model((dir_ / "b.yaml").string()).positions_L.size());
  EXPECT_TRUE(m.rotation_pivot_L_m.isApprox(m.bounds_L().center()));
  write("u.yaml", sidecar("t.obj") + "exclude: [drag_shute]\n");
  EXPECT_THROW(load_model((dir_ / "u.yaml").string()), io::ConfigError);
  write("w.yaml", sidecar("t.obj") + "exclude: [body, chute]\n");
  EXPECT_THROW(load_model((dir_ / "w.yaml").string()), io::ConfigError);  // nothing left
}

TEST(Model, TheSidecarCarriesTheRotationPivotAndTheBoom) {
  // The KC-135R's are the values the update and the formation had built in; the KC-46A-like
  // tanker's boom is its mesh's own, and its pivot is the middle of its bounds.
  const Mesh k = load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  EXPECT_TRUE(k.rotation_pivot_L_m.isApprox(Eigen::Vector3f(-20.0f, 0.0f, 0.0f)));
  const ModelFormation kf =
      read_model_formation(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  ASSERT_TRUE(kf.boom_pivot_L_m && kf.boom_length_m && kf.boom_elevation_deg);
  EXPECT_TRUE(kf.boom_pivot_L_m->isApprox(Eigen::Vector3d(-30.0, 0.0, 1.8)));
  EXPECT_DOUBLE_EQ(*kf.boom_length_m, 12.0);
  EXPECT_DOUBLE_EQ(*kf.boom_elevation_deg, 30.0);
  const Mesh a = load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc46a.yaml");
  EXPECT_TRUE(a.rotation_pivot_L_m.isApprox(a.bounds_L().center()));
  // Published dimensions: length 50.5 m (nose to tail cone, the boom left out), span 48.1 m.
  const Eigen::AlignedBox3f b = a.bounds_L_excluding({"boom"});
  EXPECT_NEAR(b.max().x() - b.min().x(), 50.5f, 0.01f);
  EXPECT_NEAR(b.max().y() - b.min().y(), 48.1f, 0.01f);
  const ModelFormation af =
      read_model_formation(std::string(PRENAV_SOURCE_DIR) + "/assets/kc46a.yaml");
  ASSERT_TRUE(af.boom_pivot_L_m && af.boom_length_m);
  // Its boom's hinge lies on its mesh: inside the bounds, in the tail cone's last 10 m.
  EXPECT_TRUE(b.contains(af.boom_pivot_L_m->cast<float>()));
  EXPECT_LT(af.boom_pivot_L_m->x(), b.min().x() + 10.0f);
}

// The FlightGear KC-135 (AC3D, third party, never committed): loaded through a sidecar made
// here. ../shared/README.md gives its raw box as about 45.5 x 15.9 x 42.0 m (x along the
// fuselage, y up, z span); the file's +x points aft (its fin sits at +x), so x_L = -x,
// z_L = -y and, right-handed, y_L = -z. Length, span and height must land on x, y, z.
TEST_F(SidecarFormats, FlightGearKc135) {
  const fs::path ac = fs::path(PRENAV_SHARED_DIR) / "models" / "flightgear-kc135" / "KC135.ac";
  if (!fs::exists(ac)) GTEST_SKIP() << "third-party model absent: " << ac.string();
  const Mesh raw = load_model_file_raw(ac.string());
  const Eigen::Vector3f raw_ext = raw.bounds_L().sizes();
  std::printf("KC135.ac: %zu triangles, raw extent %.2f x %.2f x %.2f\n", raw.triangle_count(),
              raw_ext.x(), raw_ext.y(), raw_ext.z());
  EXPECT_NEAR(raw_ext.x(), 45.5f, 0.5f);  // README figures, quoted to 0.1 m
  EXPECT_NEAR(raw_ext.y(), 15.9f, 0.5f);
  EXPECT_NEAR(raw_ext.z(), 42.0f, 0.5f);
  write("kc135.yaml", "model: " + ac.string() +
                          "\nmetres_per_unit: 1.0\naxes_L: \"-x -z -y\"\n"
                          "origin_rule: forward_most_vertex\n");
  const Mesh m = load_model((dir_ / "kc135.yaml").string());
  const Eigen::Vector3f ext = m.bounds_L().sizes();
  EXPECT_NEAR(ext.x(), raw_ext.x(), 1e-3f);
  EXPECT_NEAR(ext.y(), raw_ext.z(), 1e-3f);
  EXPECT_NEAR(ext.z(), raw_ext.y(), 1e-3f);
  EXPECT_NEAR(m.bounds_L().max().x(), 0.0f, 1e-4f);  // origin at the forward-most vertex
  // x_L really is forward: the fin tip (the highest point, least z_L) is in the aft half.
  Eigen::Vector3f top = m.positions_L.front();
  for (const auto& p : m.positions_L) {
    if (p.z() < top.z()) top = p;
  }
  EXPECT_LT(top.x(), -0.5f * ext.x());
}

}  // namespace
}  // namespace prenav::render
