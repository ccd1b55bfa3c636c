#pragma once
// The object: a convex polyhedron (vertices, faces, edges in the body frame, origin at the CoM),
// a solid rigid body built on it, and its support states on the table (SS vertex, DS edge,
// QS face).

#include <Eigen/Core>
#include <vector>

namespace pivot::model {

/// A face: a loop of vertex indices, counter-clockwise seen from outside, and its outward unit
/// normal (body frame).
struct Face {
  std::vector<int> vertices{};
  Eigen::Vector3d normal_body{Eigen::Vector3d::Zero()};
};

/// An edge between two vertex indices, a < b.
struct Edge {
  int a{};
  int b{};
};

/// A convex polyhedron in its body frame. Immutable after construction.
class ConvexPolyhedron {
 public:
  /// Validates the input (finite vertices, each face >= 3 distinct valid indices, unit-length
  /// outward normals, every vertex on or behind every face plane) and derives the edge list from
  /// the faces. Throws std::invalid_argument naming the offending element.
  ConvexPolyhedron(std::vector<Eigen::Vector3d> vertices_body, std::vector<Face> faces);

  /// An axis-aligned box centred at the origin. Vertex i has coordinates
  /// (±size_x/2, ±size_y/2, ±size_z/2) with the sign of axis k positive iff bit k of i is set.
  /// Faces are ordered -x, +x, -y, +y, -z, +z. Throws on sizes that are not finite and > 0.
  static ConvexPolyhedron make_box(double size_x, double size_y, double size_z);

  const std::vector<Eigen::Vector3d>& vertices() const noexcept { return vertices_; }
  const std::vector<Face>& faces() const noexcept { return faces_; }
  const std::vector<Edge>& edges() const noexcept { return edges_; }

  /// Index of the edge joining vertices a and b (either order), or -1.
  int find_edge(int a, int b) const noexcept;

 private:
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Face> faces_;
  std::vector<Edge> edges_;
};

/// Support state of the object on the table: single (one vertex), double (an edge) or
/// quadruple (a face) support, after the paper's SS / DS / QS.
enum class SupportState { kSS, kDS, kQS };

/// What touches the table. Only the field of the state is meaningful; the others are -1.
struct Support {
  SupportState state{SupportState::kQS};
  int vertex{-1};  ///< kSS: the pivot vertex
  int edge{-1};    ///< kDS: index into ConvexPolyhedron::edges()
  int face{-1};    ///< kQS: index into ConvexPolyhedron::faces()
};

/// The bottom of the polyhedron at orientation R_world_body: the vertices whose world height is
/// within tolerance_m of the lowest one decide the state (1: SS, 2 sharing an edge: DS, >= 3 on
/// one face: QS). If two lowest vertices share no edge (or >= 3 share no face), which can only
/// happen with a too-large tolerance, the single lowest vertex is returned as SS.
/// Throws std::invalid_argument on a negative or non-finite tolerance.
Support find_support(const ConvexPolyhedron& shape, const Eigen::Matrix3d& R_world_body,
                     double tolerance_m = 1e-6);

/// A rigid body: a convex polyhedron with mass, CoM and inertia. The body frame's origin is the
/// polyhedron's origin; for make_solid_box it is the CoM.
class RigidBody {
 public:
  /// Throws std::invalid_argument unless mass > 0 and finite, com finite, inertia_com symmetric
  /// positive definite and satisfying the triangle inequalities of principal moments.
  RigidBody(ConvexPolyhedron shape, double mass_kg, const Eigen::Matrix3d& inertia_com_body,
            const Eigen::Vector3d& com_body = Eigen::Vector3d::Zero());

  /// A homogeneous solid box: I = m/12 diag(y²+z², x²+z², x²+y²) about the CoM (the origin).
  static RigidBody make_solid_box(double size_x, double size_y, double size_z, double mass_kg);

  const ConvexPolyhedron& shape() const noexcept { return shape_; }
  double mass() const noexcept { return mass_; }
  const Eigen::Vector3d& com_body() const noexcept { return com_body_; }
  const Eigen::Matrix3d& inertia_com_body() const noexcept { return inertia_com_body_; }

  /// Inertia about a body-frame point (parallel-axis theorem):
  /// I_p = I_com + m (|d|² I3 - d dᵀ), d = point - com.
  Eigen::Matrix3d inertia_about(const Eigen::Vector3d& point_body) const noexcept;

 private:
  ConvexPolyhedron shape_;
  double mass_;
  Eigen::Matrix3d inertia_com_body_;
  Eigen::Vector3d com_body_;
};

}  // namespace pivot::model
