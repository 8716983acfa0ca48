// Image-based visual servoing for crop-row following on ViSP (see row_servo.h).
#include "row_servo.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpPixelMeterConversion.h>
#include <visp3/core/vpRotationMatrix.h>
#include <visp3/core/vpTranslationVector.h>
#include <visp3/visual_features/vpFeatureLine.h>

namespace croprow {
namespace {

void require(bool ok, const std::string &what) {
  if (!ok) throw std::invalid_argument("IbvsParams: " + what);
}

bool finite(double x) { return std::isfinite(x); }

}  // namespace

IbvsRowController::IbvsRowController(const IbvsParams &p) : p_(p), eJe_(6, 3, 0.0) {
  require(finite(p.fx) && p.fx > 0 && finite(p.fy) && p.fy > 0, "fx, fy must be finite and > 0");
  require(finite(p.cx) && finite(p.cy), "cx, cy must be finite");
  require(finite(p.height) && p.height > 0, "height must be > 0 m");
  require(finite(p.tilt) && p.tilt > 0 && p.tilt < M_PI / 2, "tilt must be in (0, pi/2) rad");
  require(finite(p.forward), "forward must be finite");
  require(finite(p.max_v) && p.max_v > 0, "max_v must be > 0");
  require(finite(p.max_omega) && p.max_omega > 0, "max_omega must be > 0");
  require(finite(p.v) && std::fabs(p.v) <= p.max_v, "|v| must be <= max_v");
  require(finite(p.gain) && p.gain > 0, "gain must be > 0");
  require(finite(p.w_x) && p.w_x >= 0 && finite(p.w_theta) && p.w_theta >= 0 &&
              p.w_x + p.w_theta > 0,
          "w_x, w_theta must be >= 0 and not both 0");
  require(finite(p.y_ref), "y_ref must be finite");

  cam_.initPersProjWithoutDistortion(p.fx, p.fy, p.cx, p.cy);
  double x_unused;
  vpPixelMeterConversion::convertPoint(cam_, p.cx, p.y_ref, x_unused, y_ref_n_);

  // base_link (x forward, y left, z up) -> camera (x right, y down, z optical axis, pitched down)
  const double s = std::sin(p.tilt), c = std::cos(p.tilt);
  vpMatrix R(3, 3, 0.0);
  R[0][1] = -1.0;
  R[1][0] = -s;
  R[1][2] = -c;
  R[2][0] = c;
  R[2][2] = -s;
  const vpRotationMatrix cRe(R);
  const vpTranslationVector e_t_c(p.forward, 0.0, p.height);
  const vpTranslationVector c_t_e = -(cRe * e_t_c);
  const vpHomogeneousMatrix cMe(c_t_e, cRe);
  cVe_.buildFrom(cMe);

  eJe_[0][0] = 1.0;  // v_x
  eJe_[1][1] = 1.0;  // v_y (only for the lateral-rate diagnostic: the robot is nonholonomic)
  eJe_[5][2] = 1.0;  // omega_z

  // ground plane n.X + height = 0, n = the up axis in the camera frame
  A_ = cRe[0][2];
  B_ = cRe[1][2];
  C_ = cRe[2][2];
  D_ = p.height;

  // the desired line must be in view and the camera must look at the ground there
  require(-(B_ * y_ref_n_ + C_) / D_ > 0, "y_ref looks at or above the horizon");
  require(nominalLateralRate() > 0,
          "this geometry and weighting give a lateral rate a <= 0: the offset would diverge");
}

bool IbvsRowController::lineFromPoints(double x1, double y1, double x2, double y2, double &rho,
                                       double &theta) {
  const double dx = x2 - x1, dy = y2 - y1;
  const double n = std::hypot(dx, dy);
  if (!(n > 1e-12) || !std::isfinite(n)) return false;
  double ct = dy / n, st = -dx / n;  // unit normal
  if (ct < 0.0 || (ct == 0.0 && st < 0.0)) {
    ct = -ct;
    st = -st;
  }
  theta = std::atan2(st, ct);
  rho = x1 * ct + y1 * st;
  return std::isfinite(rho) && std::isfinite(theta);
}

vpMatrix IbvsRowController::lineInteraction(double rho, double theta) const {
  vpFeatureLine line;
  line.buildFrom(rho, theta, A_, B_, C_, D_);
  return line.interaction();  // rows: rho, theta
}

vpMatrix IbvsRowController::interaction(double rho, double theta) const {
  const vpMatrix L = lineInteraction(rho, theta);
  // X = (rho - y_ref sin(theta)) / cos(theta)
  const double c = std::cos(theta), s = std::sin(theta);
  const double d_rho = 1.0 / c;
  const double d_theta = (rho * s - y_ref_n_) / (c * c);
  vpMatrix Ls(2, 6);
  for (unsigned int j = 0; j < 6; ++j) {
    Ls[0][j] = d_rho * L[0][j] + d_theta * L[1][j];
    Ls[1][j] = L[1][j];
  }
  return Ls;
}

vpMatrix IbvsRowController::jacobian(double rho, double theta) const {
  return interaction(rho, theta) * vpMatrix(cVe_) * eJe_;
}

double IbvsRowController::nominalLateralRate() const {
  const vpMatrix J = jacobian(0.0, 0.0);
  const double num = p_.w_x * J[0][2] * J[0][1] + p_.w_theta * J[1][2] * J[1][1];
  const double den = p_.w_x * J[0][2] * J[0][2] + p_.w_theta * J[1][2] * J[1][2];
  return den > 0 ? num / den : 0.0;
}

IbvsResult IbvsRowController::compute(double ax, double ay, double bx, double by) const {
  IbvsResult r;
  if (!(finite(ax) && finite(ay) && finite(bx) && finite(by))) {
    r.reason = "non-finite input";
    return r;
  }
  // far beyond any image: the features would be meaningless (and may overflow)
  const double big = 1e6;
  if (std::fabs(ax) > big || std::fabs(ay) > big || std::fabs(bx) > big || std::fabs(by) > big) {
    r.reason = "input out of range";
    return r;
  }
  double x1, y1, x2, y2;
  vpPixelMeterConversion::convertPoint(cam_, ax, ay, x1, y1);
  vpPixelMeterConversion::convertPoint(cam_, bx, by, x2, y2);
  if (!lineFromPoints(x1, y1, x2, y2, r.rho, r.theta)) {
    r.reason = "degenerate row segment";
    return r;
  }
  if (std::cos(r.theta) < 0.1) {  // within 6 deg of horizontal: no row to follow
    r.reason = "row line nearly horizontal";
    return r;
  }
  r.x_ref = (r.rho - y_ref_n_ * std::sin(r.theta)) / std::cos(r.theta);
  r.error = {{r.x_ref, r.theta}};

  const vpMatrix J = jacobian(r.rho, r.theta);
  const double w[2] = {p_.w_x, p_.w_theta};
  double num = 0.0, den = 0.0, lat = 0.0;
  for (unsigned int i = 0; i < 2; ++i) {
    r.j_v[i] = J[i][0];
    r.j_lat[i] = J[i][1];
    r.j_omega[i] = J[i][2];
    num += w[i] * J[i][2] * (p_.gain * r.error[i] + J[i][0] * p_.v);
    den += w[i] * J[i][2] * J[i][2];
    lat += w[i] * J[i][2] * J[i][1];
  }
  if (!(den > 1e-12) || !finite(num)) {
    r.reason = "singular task Jacobian";
    return r;
  }
  r.lateral_rate = lat / den;
  r.omega_raw = -num / den;
  r.omega = std::max(-p_.max_omega, std::min(p_.max_omega, r.omega_raw));
  r.saturated = r.omega != r.omega_raw;
  r.v = std::max(-p_.max_v, std::min(p_.max_v, p_.v));
  r.valid = finite(r.omega) && finite(r.v);
  if (!r.valid) {
    r.v = r.omega = 0.0;
    r.reason = "non-finite command";
  }
  return r;
}

}  // namespace croprow
