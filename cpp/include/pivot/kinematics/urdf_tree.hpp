#pragma once
// URDF (urdfdom) -> KDL::Tree, our own walk (no kdl_parser: in Debian it drags ROS in).

#include <kdl/tree.hpp>
#include <memory>
#include <string>

namespace urdf {
class ModelInterface;
}

namespace pivot::kinematics {

/// A parsed URDF: the urdfdom model (joint limits, names) and the KDL tree built from it.
struct UrdfModel {
  std::shared_ptr<urdf::ModelInterface> urdf;
  KDL::Tree tree;
};

/// Reads and parses a URDF file. Throws std::invalid_argument if the file does not exist or cannot
/// be read, or if urdfdom rejects it (urdfdom's own message is quoted in ours: a revolute or
/// prismatic joint without <limit>, a malformed number, an unknown parent link), or if it holds a
/// joint type KDL cannot represent here (floating, planar) or a moving joint with a zero axis.
UrdfModel load_urdf_file(const std::string& path);
/// Same from an XML string; `source` names it in error messages.
UrdfModel load_urdf_string(const std::string& xml, const std::string& source = "<string>");

/// Walks a urdfdom model into a KDL::Tree rooted at the model's root link. Joint types:
/// revolute/continuous -> RotAxis, prismatic -> TransAxis, fixed -> None; each segment's tip
/// frame is the joint's origin, the axis is expressed in the parent link's frame; inertias are
/// carried over when present (mass, CoM, rotational inertia rotated into the link frame).
KDL::Tree to_kdl_tree(const urdf::ModelInterface& model);

}  // namespace pivot::kinematics
