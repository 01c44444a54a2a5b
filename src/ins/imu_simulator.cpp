#include <prenav/ins/imu_simulator.hpp>

#include <cmath>
#include <stdexcept>

namespace prenav::ins {

ImuSimulator::ImuSimulator(const ImuErrorModel& model, std::uint64_t seed)
    : model_(model),
      rng_(seed),
      gyro_bias_(model.gyro_bias_sigma_rad_per_s, model.gyro_bias_time_constant_s),
      accel_bias_(model.accel_bias_sigma_m_per_s2, model.accel_bias_time_constant_s) {
  // Fixed draw order: scale factors (gyro, accel), initial biases (gyro, accel).
  for (int i = 0; i < 3; ++i) gyro_scale_factor_[i] = model.gyro_scale_factor_sigma * normal_(rng_);
  for (int i = 0; i < 3; ++i) {
    accel_scale_factor_[i] = model.accel_scale_factor_sigma * normal_(rng_);
  }
  gyro_bias_.draw_stationary(rng_, normal_);
  accel_bias_.draw_stationary(rng_, normal_);
}

ImuSample ImuSimulator::corrupt(const ImuSample& ideal) {
  const double dt = ideal.dt_s;
  if (!(dt > 0.0)) throw std::invalid_argument("ImuSimulator::corrupt: dt_s must be > 0");
  // Per sample: advance the biases (except before the first), then the white noise.
  if (started_) {
    gyro_bias_.step(dt, rng_, normal_);
    accel_bias_.step(dt, rng_, normal_);
  }
  started_ = true;
  const double sqrt_dt = std::sqrt(dt);
  const double gyro_noise_std = model_.gyro_arw_rad_per_sqrt_s * sqrt_dt;
  const double accel_noise_std = model_.accel_vrw_m_per_s_per_sqrt_s * sqrt_dt;

  ImuSample m;
  m.t_s = ideal.t_s;
  m.dt_s = dt;
  for (int i = 0; i < 3; ++i) {
    m.dtheta_ib_b[i] = (1.0 + gyro_scale_factor_[i]) * ideal.dtheta_ib_b[i] +
                       gyro_bias_.value()[i] * dt + gyro_noise_std * normal_(rng_);
  }
  for (int i = 0; i < 3; ++i) {
    m.dv_ib_b[i] = (1.0 + accel_scale_factor_[i]) * ideal.dv_ib_b[i] + accel_bias_.value()[i] * dt +
                   accel_noise_std * normal_(rng_);
  }
  return m;
}

}  // namespace prenav::ins
