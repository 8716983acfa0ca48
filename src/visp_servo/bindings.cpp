// pybind11 module croprow_visp_servo: the ViSP row-following IBVS for croprow_ros1.control.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <visp3/core/vpConfig.h>

#include <string>
#include <vector>

#include "row_servo.h"

namespace py = pybind11;
using croprow::IbvsParams;
using croprow::IbvsResult;
using croprow::IbvsRowController;

namespace {

std::vector<std::vector<double>> toRows(const vpMatrix &M) {
  std::vector<std::vector<double>> rows(M.getRows(), std::vector<double>(M.getCols()));
  for (unsigned int i = 0; i < M.getRows(); ++i)
    for (unsigned int j = 0; j < M.getCols(); ++j) rows[i][j] = M[i][j];
  return rows;
}

py::dict diagnostics(const IbvsResult &r) {
  py::dict d;
  d["valid"] = r.valid;
  d["reason"] = r.reason;
  d["omega_raw"] = r.omega_raw;
  d["saturated"] = r.saturated;
  d["rho"] = r.rho;
  d["theta"] = r.theta;
  d["x_ref"] = r.x_ref;
  d["error"] = r.error;
  d["j_v"] = r.j_v;
  d["j_lat"] = r.j_lat;
  d["j_omega"] = r.j_omega;
  d["lateral_rate"] = r.lateral_rate;
  return d;
}

}  // namespace

PYBIND11_MODULE(croprow_visp_servo, m) {
  m.doc() = "ViSP image-based visual servoing for crop-row following (croprow_ros1)";
  m.attr("VISP_VERSION") = std::to_string(VISP_VERSION_MAJOR) + "." +
                          std::to_string(VISP_VERSION_MINOR) + "." +
                          std::to_string(VISP_VERSION_PATCH);

  py::class_<IbvsParams>(m, "IbvsParams", "Parameters (scan-space px, m, rad, m/s, 1/s).")
      .def(py::init<>())
      .def_readwrite("fx", &IbvsParams::fx)
      .def_readwrite("fy", &IbvsParams::fy)
      .def_readwrite("cx", &IbvsParams::cx)
      .def_readwrite("cy", &IbvsParams::cy)
      .def_readwrite("height", &IbvsParams::height)
      .def_readwrite("tilt", &IbvsParams::tilt)
      .def_readwrite("forward", &IbvsParams::forward)
      .def_readwrite("v", &IbvsParams::v)
      .def_readwrite("gain", &IbvsParams::gain)
      .def_readwrite("w_x", &IbvsParams::w_x)
      .def_readwrite("w_theta", &IbvsParams::w_theta)
      .def_readwrite("y_ref", &IbvsParams::y_ref)
      .def_readwrite("max_v", &IbvsParams::max_v)
      .def_readwrite("max_omega", &IbvsParams::max_omega);

  py::register_exception<std::invalid_argument>(m, "ParameterError", PyExc_ValueError);

  py::class_<IbvsRowController>(m, "IbvsRowController")
      .def(py::init<const IbvsParams &>(), py::arg("params"))
      .def(
          "compute",
          [](const IbvsRowController &c, double ax, double ay, double bx, double by) {
            const IbvsResult r = c.compute(ax, ay, bx, by);
            return py::make_tuple(r.v, r.omega, diagnostics(r));
          },
          py::arg("ax"), py::arg("ay"), py::arg("bx"), py::arg("by"),
          "Row A=(ax, ay) -> P_r=(bx, by) in scan-space px -> (v, omega, diagnostics).")
      .def(
          "interaction",
          [](const IbvsRowController &c, double rho, double theta) {
            return toRows(c.interaction(rho, theta));
          },
          "2x6 interaction matrix of (X, theta).")
      .def(
          "line_interaction",
          [](const IbvsRowController &c, double rho, double theta) {
            return toRows(c.lineInteraction(rho, theta));
          },
          "2x6 interaction matrix of vpFeatureLine (rho, theta) on the ground plane.")
      .def(
          "jacobian",
          [](const IbvsRowController &c, double rho, double theta) {
            return toRows(c.jacobian(rho, theta));
          },
          "2x3 Jacobian of (X, theta) w.r.t. (v_x, v_y, omega_z).")
      .def("twist_matrix", [](const IbvsRowController &c) { return toRows(vpMatrix(c.cVe())); },
           "6x6 vpVelocityTwistMatrix cVe.")
      .def("nominal_lateral_rate", &IbvsRowController::nominalLateralRate,
           "a [1/m] at the desired features: the lateral offset's pole is -a*v.")
      .def_property_readonly("y_ref_normalised", &IbvsRowController::yRefNormalised);

  m.def(
      "line_from_points",
      [](double x1, double y1, double x2, double y2) -> py::object {
        double rho, theta;
        if (!IbvsRowController::lineFromPoints(x1, y1, x2, y2, rho, theta)) return py::none();
        return py::make_tuple(rho, theta);
      },
      "(rho, theta) of the line through two normalised points, or None.");
}
