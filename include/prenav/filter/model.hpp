#pragma once
// Process model of the EKF: the lead's nominal kinematics (3.9)-(3.14), the linearised error
// dynamics F, G of (3.20)-(3.21), and their Van Loan discretisation (2.5)-(2.7).
#include <prenav/filter/config.hpp>
#include <prenav/filter/state.hpp>

namespace prenav::filter {

/// Advance the lead's nominal over dt by its model with the noise at its mean (zero): the
/// v_x deviation and roll/pitch decay as exp(-dt/tau), v_y, v_z hold, the heading turns at
/// g tan(phi) / v_x (3.14) and the position moves with C_L^n v_L (3.16), the rates taken at
/// mid-interval (midpoint rule; exact for the constant-rate straight and level case).
void propagate_lead(LeadState& lead, const LeadModelConfig& model, double vx_ref_m_per_s,
                    double dt_s);

/// The linearised error dynamics dx' = F dx + G w about the nominal `x`, with f_ib_n the
/// wing's specific force resolved in n (mean over the interval being discretised).
void error_dynamics(const NominalState& x, const Vec3& f_ib_n, const FilterConfig& config, Mat24& F,
                    Mat24x18& G);

/// The second moment E[a a^T] (m^2/s^2, resolved like the lead position error) of the
/// second-order term a = 1/2 [phi x]^2 u of the lead's velocity rotation, u = C_L_nL v_L_L and
/// phi = E_L eps_L ~ N(0, E_L P_att E_L^T) its attitude error as a rotation vector:
/// C(rpy + eps) v = (I + [phi x] + 1/2 [phi x]^2 + ...) u. (3.16)/(3.20) keep the first order;
/// the second is along the flight path, -1/2 |phi_perp|^2 |u|, 0.76 m/s for a 5 deg heading
/// error at 200 m/s, which the first-order filter cannot see and a frame then blames on the
/// lead's velocity. Its second moment, not its variance, so that its mean (a bias) is covered
/// too. Exact for Gaussian phi: 27-point Gauss-Hermite (degree 5 per axis; a a^T is quartic).
Mat3 lead_velocity_second_order_moment(const NominalState& x, const Mat3& P_att_L);

/// Van Loan (2.5)-(2.7): with A = [-F, G Q G^T; 0, F^T] dt and B = expm(A),
/// Phi = B22^T (= expm(F dt)) and Q_k = B22^T B12. q_psd is the diagonal of Q. No heap
/// allocation (fixed-size 48x48 matrices and Eigen's Pade exponential).
void van_loan(const Mat24& F, const Mat24x18& G, const Vec18& q_psd, double dt_s, Mat24& Phi,
              Mat24& Qd);

}  // namespace prenav::filter
