#pragma once
// One IMU output. The API takes *increments* (integrated angular rate and specific force over
// the sample interval), not rates: that is what a strapdown IMU actually delivers, it loses no
// information between samples (a rate is a point value; an increment is exact over the whole
// interval) and it lets the mechanization apply coning and sculling corrections. Recorded
// rates (e.g. an EuRoC imu0/data.csv) convert through from_rates().
#include <Eigen/Core>

namespace prenav::ins {

struct ImuSample {
  double t_s = 0.0;                                       // time at the end of the interval
  double dt_s = 0.0;                                      // interval length
  Eigen::Vector3d dtheta_ib_b = Eigen::Vector3d::Zero();  // integral of omega_ib_b dt (rad)
  Eigen::Vector3d dv_ib_b = Eigen::Vector3d::Zero();      // integral of f_ib_b dt (m/s)

  /// From rates held constant over the interval ending at t_s.
  static ImuSample from_rates(double t_s, double dt_s, const Eigen::Vector3d& omega_ib_b,
                              const Eigen::Vector3d& f_ib_b) {
    return ImuSample{t_s, dt_s, omega_ib_b * dt_s, f_ib_b * dt_s};
  }
  Eigen::Vector3d omega_ib_b() const { return dtheta_ib_b / dt_s; }
  Eigen::Vector3d f_ib_b() const { return dv_ib_b / dt_s; }
};

}  // namespace prenav::ins
