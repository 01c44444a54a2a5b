#pragma once
// Corrupts ideal IMU increments with the error model (3.1)-(3.4) of an ImuErrorModel.
//
// Per sample of length dt, per axis:
//   dtheta_m = (1 + s_g) dtheta + b dt + n_g,   n_g ~ N(0, ARW^2 dt)
//   dv_m     = (1 + s_a) dv     + a dt + n_a,   n_a ~ N(0, VRW^2 dt)
// White rate noise of PSD ARW^2 integrates over dt to an increment of variance ARW^2 dt
// (that is what "random walk" means). The biases b, a are first-order Gauss-Markov processes
// (gauss_markov.hpp), started from their stationary N(0, sigma^2) and stepped exactly between
// samples; within one interval the bias is held (its change over dt is ~dt/tau ~ 1e-6 of
// itself). The scale-factor errors s are drawn once, N(0, sigma_ppm * 1e-6), per axis.
//
// Deterministic: one std::mt19937_64 seeded with `seed` feeds every draw in a fixed order,
// so the same seed and the same ideal samples give bit-identical output (on one toolchain;
// std::normal_distribution is implementation-defined across standard libraries).
#include <prenav/ins/gauss_markov.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/ins/imu_sample.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <random>

namespace prenav::ins {

class ImuSimulator {
 public:
  ImuSimulator(const ImuErrorModel& model, std::uint64_t seed);

  /// The measured sample for one ideal sample (same t_s and dt_s). No heap allocation.
  ImuSample corrupt(const ImuSample& ideal);

  /// The biases that corrupted the latest sample (before the first call: those that will
  /// corrupt the first one).
  const Eigen::Vector3d& gyro_bias_rad_per_s() const { return gyro_bias_.value(); }
  const Eigen::Vector3d& accel_bias_m_per_s2() const { return accel_bias_.value(); }
  /// The per-axis scale-factor errors of this run (dimensionless).
  const Eigen::Vector3d& gyro_scale_factor() const { return gyro_scale_factor_; }
  const Eigen::Vector3d& accel_scale_factor() const { return accel_scale_factor_; }
  const ImuErrorModel& model() const { return model_; }

 private:
  ImuErrorModel model_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Eigen::Vector3d gyro_scale_factor_;
  Eigen::Vector3d accel_scale_factor_;
  GaussMarkov3 gyro_bias_;
  GaussMarkov3 accel_bias_;
  bool started_ = false;
};

}  // namespace prenav::ins
