// libFuzzer target (make fuzz): the input's bytes are URDF XML. They go through our reader
// (pivot::kinematics::load_urdf_string: urdfdom, then our walk into a KDL::Tree), then arm chains
// are built between links of the tree (ArmKinematics: root -> each leaf, one leaf -> another) and
// each chain is driven once: FK, the Jacobian, velocity IK and a few position-IK iterations.
//
// Rejecting a URDF with std::invalid_argument is the documented outcome for bad input. Anything
// else is a crash: another exception escaping (reported, then abort), an exception out of the
// noexcept hot path (std::terminate), or an ASan/UBSan report.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <utility>
#include <vector>

#include "pivot/kinematics/arm_kinematics.hpp"
#include "pivot/kinematics/urdf_tree.hpp"

namespace {

using pivot::kinematics::ArmKinematics;
using pivot::kinematics::IkSettings;
using pivot::kinematics::UrdfModel;

constexpr std::size_t kMaxLeaves = 4;  // bounds the work per input: chains grow as leaves²

// (base, tip) pairs: the root to each of the first leaves (an arm on its torso), and the first
// leaf to the second (a chain that goes up the tree, then down).
std::vector<std::pair<std::string, std::string>> chain_ends(const KDL::Tree& tree) {
  const std::string root = tree.getRootSegment()->first;
  std::vector<std::string> leaves;
  for (const auto& [name, element] : tree.getSegments()) {
    if (GetTreeElementChildren(element).empty() && name != root) leaves.push_back(name);
    if (leaves.size() == kMaxLeaves) break;
  }
  std::vector<std::pair<std::string, std::string>> ends;
  for (const std::string& leaf : leaves) ends.emplace_back(root, leaf);
  if (leaves.size() >= 2) ends.emplace_back(leaves[0], leaves[1]);
  return ends;
}

void drive(ArmKinematics& arm) {
  const Eigen::Index n = arm.num_joints();
  const Eigen::VectorXd q = arm.posture();  // mid-range, 0 for unlimited joints
  Eigen::Isometry3d T_base_tip;
  if (!arm.fk(q, T_base_tip)) return;  // NaN origins in the URDF: refused, fine
  Eigen::MatrixXd J(6, n);
  arm.jacobian(q, J);
  pivot::kinematics::Vector6d twist;
  twist << 0.01, -0.02, 0.03, 0.1, -0.1, 0.05;
  Eigen::VectorXd qdot(n), q_out(n);
  arm.velocity_ik(q, twist, qdot);
  const Eigen::Vector3d target = T_base_tip.translation() + Eigen::Vector3d(0.01, 0.0, -0.01);
  const Eigen::Quaterniond orientation(T_base_tip.linear());
  arm.ik(target, orientation, q, q_out);
  // At the limits too: the joint-weighting and limit-push branches of velocity_ik.
  const Eigen::VectorXd lower = arm.lower_limits().cwiseMax(-10.0);
  const Eigen::VectorXd upper = arm.upper_limits().cwiseMin(10.0);
  arm.velocity_ik(lower, twist, qdot);
  arm.velocity_ik(upper, twist, qdot);
}

void run(const std::string& xml) {
  const UrdfModel model = pivot::kinematics::load_urdf_string(xml, "<fuzz input>");
  IkSettings settings;
  settings.max_iterations = 5;  // a few iterations exercise the loop; convergence is not the point
  for (const auto& [base, tip] : chain_ends(model.tree)) {
    try {
      ArmKinematics arm(model, base, tip, /*min_joints=*/0, settings);
      drive(arm);
    } catch (const std::invalid_argument&) {
      // this pair has no chain: try the next one
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  try {
    run(xml);
  } catch (const std::invalid_argument&) {
    // the reader rejected the URDF, as documented
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_urdf: unexpected %s: %s\n", typeid(e).name(), e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "fuzz_urdf: unexpected exception of a non-std type\n");
    std::abort();
  }
  return 0;
}
