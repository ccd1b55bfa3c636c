// pivotcpp._core: the pybind11 module. One bind_<area>.cpp per area; no logic here.
#include <pybind11/pybind11.h>

#include "pivot/version.hpp"

namespace py = pybind11;

namespace pivot::bindings {
void bind_model(py::module_& m);
void bind_qp(py::module_& m);
void bind_mpc(py::module_& m);
void bind_control(py::module_& m);
void bind_graph(py::module_& m);
void bind_runtime(py::module_& m);
void bind_kinematics(py::module_& m);
void bind_realtime(py::module_& m);
void bind_vision(py::module_& m);
}  // namespace pivot::bindings

PYBIND11_MODULE(_core, m) {
  m.doc() = "pivotcpp's C++ core: model, qp, mpc, control, graph, runtime";
  m.def("version", &pivot::version, "The C++ library's version string.");
  auto model = m.def_submodule("model", "The object: polyhedron, inertia, rotations");
  pivot::bindings::bind_model(model);
  auto qp = m.def_submodule("qp", "Our header-only dense QP solver");
  pivot::bindings::bind_qp(qp);
  auto mpc = m.def_submodule("mpc", "The pivot MPC (the paper's Section III)");
  pivot::bindings::bind_mpc(mpc);
  auto control = m.def_submodule("control", "Impedance and admittance control");
  pivot::bindings::bind_control(control);
  auto graph = m.def_submodule("graph", "The gait graph (the paper's Section IV)");
  pivot::bindings::bind_graph(graph);
  auto runtime = m.def_submodule("runtime", "The controller tick");
  pivot::bindings::bind_runtime(runtime);
  pivot::bindings::bind_realtime(runtime);
  auto kinematics = m.def_submodule("kinematics", "URDF -> KDL chains: FK and IK");
  pivot::bindings::bind_kinematics(kinematics);
  auto vision = m.def_submodule("vision", "AprilTag detection and the box's pose from cameras");
  pivot::bindings::bind_vision(vision);
}
