// Image-based visual servoing for crop-row following on ViSP (croprow_ros1).
//
// Features (Cherubini and Chaumette's row-following formulation): the row line of the image in
// normalised coordinates, as ViSP's vpFeatureLine (rho, theta) on the ground plane, reduced to
// s = (X, theta) with X the line's x at the image row y_ref (P_r's row, the image bottom).
// The desired features are (0, 0): the row runs under the robot's centre line, parallel to it.
// The forward speed v is imposed; with s_dot = J_v v + J_w omega (J = L_s cVe eJe), omega solves
//   min_omega || W^(1/2) (J_v v + J_w omega + gain * e) ||^2,
//   omega = -(J_w^T W J_w)^-1 J_w^T W (gain * e + J_v v).
// Linearised about the row the closed loop has the poles -gain and -a v, a = J_w^T W J_lat /
// J_w^T W J_w [1/m] (J_lat: the features' Jacobian w.r.t. a lateral motion), so both the feature
// error and the lateral offset converge, without oscillation, when a > 0 (checked on construction).
#pragma once

#include <array>
#include <string>

#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpMatrix.h>
#include <visp3/core/vpVelocityTwistMatrix.h>

namespace croprow {

struct IbvsParams {
  // No defaults here: every field is set from the Python dataclass croprow_ros1.control.IbvsParams
  // (croprow_ros1.control.ibvs.to_cpp_params), the one source of the defaults and ranges.
  // Zero-initialised, so a forgotten field is rejected by IbvsRowController (fx = 0).
  // camera intrinsics in the scan space (camera_info scaled to 512x512) [px]
  double fx{}, fy{}, cx{}, cy{};
  // camera mounting on base_link: height above ground [m], pitch below horizontal [rad],
  // forward offset from the rotation centre [m]
  double height{}, tilt{}, forward{};
  double v{};          // imposed forward speed [m/s]
  double gain{};       // feature convergence rate lambda [1/s]
  double w_x{};        // weight of the X error [-]
  double w_theta{};    // weight of the theta error [-]
  double y_ref{};      // image row of the X feature, scan space [px]
  double max_v{};      // |v| limit [m/s]
  double max_omega{};  // |omega| limit [rad/s]
};

struct IbvsResult {
  bool valid = false;
  std::string reason;      // why the result is invalid ("" when valid)
  double v = 0.0, omega = 0.0;   // clamped command [m/s], [rad/s]
  double omega_raw = 0.0;        // omega before clamping [rad/s]
  bool saturated = false;
  double rho = 0.0, theta = 0.0; // current line, normalised (rho) [-] and [rad]
  double x_ref = 0.0;            // X feature (line x at y_ref), normalised [-]
  std::array<double, 2> error{{0.0, 0.0}};   // e = s - s* = (X, theta)
  std::array<double, 2> j_v{{0.0, 0.0}};     // ds/dv      [1/m], [rad/m]
  std::array<double, 2> j_lat{{0.0, 0.0}};   // ds/dv_y    [1/m], [rad/m]
  std::array<double, 2> j_omega{{0.0, 0.0}}; // ds/domega  [1/rad], [-]
  double lateral_rate = 0.0;     // a [1/m]: the lateral offset's pole is -a*v
};

class IbvsRowController {
 public:
  // Throws std::invalid_argument on a bad parameter or a geometry where the lateral offset would
  // not converge (a <= 0 at the desired features).
  explicit IbvsRowController(const IbvsParams &params);

  // Row segment from A = (ax, ay) to P_r = (bx, by) in scan-space pixels. Never throws; a
  // degenerate or non-finite input gives valid = false and a zero command.
  IbvsResult compute(double ax, double ay, double bx, double by) const;

  // 2x6 interaction matrix of (X, theta) for the line (rho, theta) (ViSP vpFeatureLine + chain).
  vpMatrix interaction(double rho, double theta) const;
  // 2x6 interaction matrix of ViSP's (rho, theta) line feature on the ground plane.
  vpMatrix lineInteraction(double rho, double theta) const;
  // 2x3 Jacobian of (X, theta) w.r.t. base_link's (v_x, v_y, omega_z).
  vpMatrix jacobian(double rho, double theta) const;
  const vpVelocityTwistMatrix &cVe() const { return cVe_; }
  const vpCameraParameters &camera() const { return cam_; }
  const IbvsParams &params() const { return p_; }
  // a [1/m] at the desired features.
  double nominalLateralRate() const;
  double yRefNormalised() const { return y_ref_n_; }

  // (rho, theta) of the line through two normalised points, theta in (-pi/2, pi/2].
  static bool lineFromPoints(double x1, double y1, double x2, double y2, double &rho,
                             double &theta);

 private:
  IbvsParams p_;
  vpCameraParameters cam_;
  vpVelocityTwistMatrix cVe_;
  vpMatrix eJe_;             // 6x3: (v_x, v_y, omega_z) -> base_link twist
  double A_, B_, C_, D_;     // ground plane in the camera frame
  double y_ref_n_;           // y_ref, normalised
};

}  // namespace croprow
