#include <prenav/geo/earth.hpp>
#include <prenav/io/atomic_file.hpp>
#include <prenav/viz/mcap_bundle.hpp>

#include <Eigen/Geometry>
#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace prenav::viz {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json num(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

json vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(num(v(i)));
  return a;
}

// x y z w of the rotation whose matrix is C (Foxglove's order).
json quat(const geo::Mat3& C) {
  Eigen::Quaterniond q(C);
  q.normalize();
  return json::array({q.x(), q.y(), q.z(), q.w()});
}

json pose(const filter::RelativeNavSolution& s, bool with_covariance) {
  json j = {{"p_LW_W_m", vec(s.p_LW_W_m)}, {"q_L_W", quat(s.C_L_W)}};
  if (with_covariance) {
    json c = json::array();
    for (int r = 0; r < 6; ++r)
      for (int k = 0; k < 6; ++k) c.push_back(num(s.cov_W(r, k)));
    j["cov_W"] = c;
  }
  return j;
}

void write_json(const fs::path& path, const json& j) {
  io::AtomicFile f(path.string());
  f.write(j.dump());
  f.commit();
}

}  // namespace

McapBundle::McapBundle(std::string dir, const std::string& name, const render::Mesh& mesh,
                       const render::CameraIntrinsics& camera, const filter::CameraMount& mount,
                       const std::string& receiver_source)
    : dir_(std::move(dir)) {
  std::error_code ec;
  fs::remove_all(dir_, ec);
  fs::create_directories(fs::path(dir_) / "images");
  write_json(fs::path(dir_) / "meta.json",
             {{"name", name},
              {"camera",
               {{"width_px", camera.width},
                {"height_px", camera.height},
                {"fx_px", camera.fx},
                {"fy_px", camera.fy},
                {"cx_px", camera.cx},
                {"cy_px", camera.cy},
                {"distortion_model", io::name_of(render::kDistortionModelNames, camera.distortion)},
                {"distortion_coefficients", camera.distortion_coefficients}}},
              // The camera's axes in W: C_c_W = C_W_c^T.
              {"camera_mount",
               {{"p_c_W_m", vec(mount.p_c_W_m)}, {"q_c_W", quat(mount.C_W_c.transpose())}}},
              {"receiver_source", receiver_source}});
  json positions = json::array(), indices = json::array();
  for (const Eigen::Vector3f& p : mesh.positions_L) {
    for (int k = 0; k < 3; ++k) positions.push_back(static_cast<double>(p(k)));
  }
  for (std::uint32_t i : mesh.indices) indices.push_back(i);
  write_json(fs::path(dir_) / "mesh.json",
             {{"frame", "L"}, {"positions_L_m", positions}, {"indices", indices}});
  rows_ = std::make_unique<io::AtomicFile>((fs::path(dir_) / "rows.jsonl").string());
}

McapBundle::~McapBundle() = default;

int McapBundle::frame(const cv::Mat& raw, const cv::Mat& overlay) {
  const int k = frames_++;
  const fs::path images = fs::path(dir_) / "images";
  const std::string cam = (images / fmt::format("cam_{:06d}.png", k)).string();
  // The overlay as JPEG (a quarter of the PNG's size: the MCAP holds one per frame).
  const std::string ov = (images / fmt::format("overlay_{:06d}.jpg", k)).string();
  if (!raw.empty() && !cv::imwrite(cam, raw)) throw std::runtime_error("cannot write " + cam);
  if (!overlay.empty() && !cv::imwrite(ov, overlay, {cv::IMWRITE_JPEG_QUALITY, 90})) {
    throw std::runtime_error("cannot write " + ov);
  }
  return k;
}

void McapBundle::row(const BundleRow& r) {
  json j;
  j["t_ns"] = r.t_ns;
  j["t_s"] = r.status.t_s;
  j["estimate"] = pose(r.estimate, true);
  j["truth"] = r.truth ? pose(*r.truth, false) : json(nullptr);
  if (r.receiver) {
    // A local NED frame at the receiver's first position: metres a viewer can show.
    if (!origin_e_) origin_e_ = r.receiver->p_eb_e;
    const geo::Lla lla = geo::ecef_to_lla(*origin_e_);
    const geo::Mat3 C_e_n = geo::C_e_n(lla.lat_rad, lla.lon_rad);
    j["receiver"] = {{"p_n_m", vec(C_e_n * (r.receiver->p_eb_e - *origin_e_))},
                     {"q_W_n", quat(C_e_n * r.receiver->C_b_e)}};
  } else {
    j["receiver"] = nullptr;
  }
  j["frame"] = r.frame >= 0 ? json(r.frame) : json(nullptr);
  j["outcome"] = nav::outcome_name(r.status.outcome);
  j["reason"] = r.status.reason;
  j["nis"] = num(r.status.nis);
  j["alert"] = r.status.alert;
  j["alert_limit_m"] = num(r.status.alert_limit_m);
  j["pl_radial_m"] = num(r.status.pl_radial_m);
  if (r.sample != nullptr) {
    j["pl_W_m"] = vec(r.sample->pl_W_m);
    j["err_W_m"] = vec(r.sample->err_p_W_m);
    j["sigma_W_m"] = vec(r.sample->sigma_p_W_m);
    j["err_att_W_deg"] = vec(r.sample->err_att_W_deg);
    j["sigma_att_W_deg"] = vec(r.sample->sigma_att_W_deg);
  }
  j["err_m"] = num(r.status.err_m);
  j["sigma_m"] = num(r.status.sigma_m);
  rows_->write(j.dump() + "\n");
}

void McapBundle::finish() {
  if (rows_) rows_->commit();
  rows_.reset();
}

}  // namespace prenav::viz
