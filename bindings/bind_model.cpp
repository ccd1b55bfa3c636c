// Python bindings of pivot::model (no logic: argument conversion and shape checks only).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <string>
#include <utility>
#include <vector>

#include "pivot/model/polyhedron.hpp"
#include "pivot/model/rotation.hpp"
#include "shape_checks.hpp"

namespace pivot::bindings {

namespace {

Eigen::MatrixXd vertices_array(const model::ConvexPolyhedron& shape) {
  Eigen::MatrixXd v(static_cast<Eigen::Index>(shape.vertices().size()), 3);
  for (std::size_t i = 0; i < shape.vertices().size(); ++i) {
    v.row(static_cast<Eigen::Index>(i)) = shape.vertices()[i].transpose();
  }
  return v;
}

}  // namespace

void bind_model(py::module_& m) {
  using namespace pivot::model;

  m.def("skew", [](const DoubleArray& v) { return skew(to_vec3(v, "v")); }, py::arg("v"),
        "[v×] (3x3): skew(v) @ a == cross(v, a)");
  m.def("log_rotation", [](const DoubleArray& R) { return log_rotation(to_mat3(R, "R")); },
        py::arg("R"), "Rotation vector (axis x angle, rad, angle in [0, pi]) of R: SO(3)'s log");
  m.def("rotation_from_euler",
        [](const DoubleArray& e) { return rotation_from_euler(to_vec3(e, "euler")); },
        py::arg("euler"), "R = Rz(yaw) Ry(pitch) Rx(roll) for euler = [roll, pitch, yaw]");
  m.def("euler_from_rotation",
        [](const DoubleArray& R) { return euler_from_rotation(to_mat3(R, "R")); }, py::arg("R"),
        "[roll, pitch, yaw] of R (PyBullet's getEulerFromQuaternion convention)");
  m.def("quaternion_from_euler",
        [](const DoubleArray& e) { return quaternion_from_euler(to_vec3(e, "euler")); },
        py::arg("euler"), "Unit quaternion (x, y, z, w) of [roll, pitch, yaw]");
  m.def("euler_from_quaternion",
        [](const DoubleArray& q) { return euler_from_quaternion(to_vec4(q, "quaternion")); },
        py::arg("quaternion"), "[roll, pitch, yaw] of a quaternion (x, y, z, w)");
  m.def("rotation_from_quaternion",
        [](const DoubleArray& q) { return rotation_from_quaternion(to_vec4(q, "quaternion")); },
        py::arg("quaternion"), "Rotation matrix of a quaternion (x, y, z, w)");
  m.def("quaternion_from_rotation",
        [](const DoubleArray& R) { return quaternion_from_rotation(to_mat3(R, "R")); },
        py::arg("R"), "Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix");
  m.def("euler_rate_matrix",
        [](const DoubleArray& e) { return euler_rate_matrix(to_vec3(e, "euler")); },
        py::arg("euler"), "The paper's W: euler_rates = W @ omega_body");
  m.def("euler_rate_matrix_inverse",
        [](const DoubleArray& e) { return euler_rate_matrix_inverse(to_vec3(e, "euler")); },
        py::arg("euler"), "W^-1: omega_body = W^-1 @ euler_rates");

  py::class_<Face>(m, "Face", "A face: vertex index loop (counter-clockwise from outside), normal")
      .def(py::init([](std::vector<int> vertices, const DoubleArray& normal) {
             return Face{std::move(vertices), to_vec3(normal, "normal_body")};
           }),
           py::arg("vertices"), py::arg("normal_body"))
      .def_readonly("vertices", &Face::vertices)
      .def_readonly("normal_body", &Face::normal_body);

  py::class_<Edge>(m, "Edge", "An edge between vertices a < b")
      .def_readonly("a", &Edge::a)
      .def_readonly("b", &Edge::b)
      .def("__repr__", [](const Edge& e) {
        return "Edge(" + std::to_string(e.a) + ", " + std::to_string(e.b) + ")";
      });

  py::class_<ConvexPolyhedron>(m, "ConvexPolyhedron",
                               "A convex polyhedron in its body frame (origin at the CoM)")
      .def(py::init([](const DoubleArray& vertices, std::vector<Face> faces) {
             vertices.require_numbers("vertices");
             if (vertices.ndim() != 2 || vertices.shape(1) != 3) {
               throw py::value_error("vertices: expected shape (N, 3), got " +
                                     shape_string(vertices));
             }
             std::vector<Eigen::Vector3d> v(static_cast<std::size_t>(vertices.shape(0)));
             for (std::size_t i = 0; i < v.size(); ++i) {
               v[i] = Eigen::Map<const Eigen::Vector3d>(vertices.data() + 3 * i);
             }
             return ConvexPolyhedron(std::move(v), std::move(faces));
           }),
           py::arg("vertices"), py::arg("faces"), "vertices: (N, 3); faces: list of Face")
      .def_static("make_box", &ConvexPolyhedron::make_box, py::arg("size_x"), py::arg("size_y"),
                  py::arg("size_z"))
      .def_property_readonly("vertices", &vertices_array, "(N, 3) body-frame vertices")
      .def_property_readonly("faces", &ConvexPolyhedron::faces)
      .def_property_readonly("edges", &ConvexPolyhedron::edges)
      .def("find_edge", &ConvexPolyhedron::find_edge, py::arg("a"), py::arg("b"));

  py::enum_<SupportState>(m, "SupportState", "Single (vertex), double (edge), quadruple (face)")
      .value("SS", SupportState::kSS)
      .value("DS", SupportState::kDS)
      .value("QS", SupportState::kQS);

  py::class_<Support>(m, "Support", "What touches the table (fields not of the state are -1)")
      .def_readonly("state", &Support::state)
      .def_readonly("vertex", &Support::vertex)
      .def_readonly("edge", &Support::edge)
      .def_readonly("face", &Support::face);

  m.def(
      "find_support",
      [](const ConvexPolyhedron& shape, const DoubleArray& R, double tolerance_m) {
        return find_support(shape, to_mat3(R, "R_world_body"), tolerance_m);
      },
      py::arg("shape"), py::arg("R_world_body"), py::arg("tolerance_m") = 1e-6,
      "The support (SS vertex, DS edge, QS face) at orientation R_world_body");

  py::class_<RigidBody>(m, "RigidBody", "A convex polyhedron with mass, CoM and inertia")
      .def(py::init([](ConvexPolyhedron shape, double mass_kg, const DoubleArray& inertia,
                       const DoubleArray& com) {
             return RigidBody(std::move(shape), mass_kg, to_mat3(inertia, "inertia_com_body"),
                              to_vec3(com, "com_body"));
           }),
           py::arg("shape"), py::arg("mass_kg"), py::arg("inertia_com_body"),
           py::arg("com_body") = std::vector<double>{0.0, 0.0, 0.0})
      .def_static("make_solid_box", &RigidBody::make_solid_box, py::arg("size_x"),
                  py::arg("size_y"), py::arg("size_z"), py::arg("mass_kg"))
      .def_property_readonly("shape", &RigidBody::shape)
      .def_property_readonly("mass", &RigidBody::mass)
      .def_property_readonly("com_body", &RigidBody::com_body)
      .def_property_readonly("inertia_com_body", &RigidBody::inertia_com_body)
      .def(
          "inertia_about",
          [](const RigidBody& body, const DoubleArray& p) {
            return body.inertia_about(to_vec3(p, "point_body"));
          },
          py::arg("point_body"), "Inertia about a body-frame point (parallel-axis theorem)");
}

}  // namespace pivot::bindings
