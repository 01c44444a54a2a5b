#include <prenav/viz/visualiser.hpp>

#include <fmt/core.h>

#include <cmath>

namespace prenav::viz {

std::string mcap_bundle_dir(const std::string& mcap_path) { return mcap_path + ".parts"; }

FrameStatus frame_status(const eval::RunSample& s, double t_s, const MeasuredFrame* record) {
  FrameStatus f;
  f.t_s = t_s;
  f.outcome = s.status;
  f.nis = s.nis;
  f.pl_radial_m = s.pl_radial_m;
  f.alert_limit_m = s.alert_limit_m;
  f.alert = s.integrity_alert > 0.5;
  f.err_m = s.err_p_W_m.norm();  // NaN without truth
  f.sigma_m = s.sigma_p_W_m.norm();
  using nav::FrameOutcome;
  if (record != nullptr && !record->result.ok()) {
    f.reason = record->result.reason;
  } else if (s.status == FrameOutcome::kGated) {
    f.reason = "the measurement failed the NIS gate (chi2(6)) against the prediction";
  } else if (s.status != FrameOutcome::kAccepted && s.status != FrameOutcome::kNone &&
             record == nullptr) {
    f.reason = "not measured";
  }
  return f;
}

Visualiser::Visualiser(const VizOptions& options, std::shared_ptr<FrameRecords> records,
                       const render::Mesh& mesh, const render::RendererConfig& believed,
                       const filter::CameraMount& mount, const std::string& name,
                       const std::string& receiver_source)
    : options_(options), records_(records ? std::move(records) : std::make_shared<FrameRecords>()) {
  OverlayOptions o;
  o.dir = options_.overlay_dir;
  o.video = !options_.overlay_dir.empty();
  o.pngs = options_.overlay_pngs;
  o.fps = options_.overlay_fps;
  overlay_ = std::make_unique<OverlayWriter>(mesh, believed, o);
  if (!options_.mcap_path.empty()) {
    bundle_ = std::make_unique<McapBundle>(mcap_bundle_dir(options_.mcap_path), name, mesh,
                                           believed.camera, mount, receiver_source);
  }
}

Visualiser::~Visualiser() = default;

void Visualiser::row(const VizRow& r) {
  const eval::RunSample& s = *r.sample;
  overlay_->note(r.t_s, s.err_p_W_m.norm(), s.sigma_p_W_m.norm());
  std::optional<MeasuredFrame> rec;
  const bool has_frame = s.status != nav::FrameOutcome::kNone;
  if (has_frame) rec = records_->take(r.frame_t_s);
  const FrameStatus status = frame_status(s, r.t_s, rec ? &*rec : nullptr);
  int frame = -1;
  const cv::Mat& raw = rec ? rec->frame : r.pixels;
  if (has_frame && !raw.empty()) {
    const cv::Mat picture = overlay_->add(raw, rec ? &*rec : nullptr, status);
    if (bundle_) frame = bundle_->frame(raw, picture);
  }
  if (bundle_) {
    BundleRow b;
    b.t_ns = r.t_ns;
    b.estimate = r.estimate->relative;
    if (r.truth != nullptr) b.truth = *r.truth;
    if (r.receiver != nullptr) b.receiver = *r.receiver;
    b.frame = frame;
    b.status = status;
    b.sample = r.sample;
    bundle_->row(b);
  }
}

void Visualiser::finish() {
  overlay_->close();
  if (bundle_) bundle_->finish();
}

}  // namespace prenav::viz
