// pivot::vision::BoxPoseEstimator: per-tag box poses, fusion, joint refinement (see the header).
#include "pivot/vision/box_pose.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "pivot/common/check.hpp"
#include "pivot/model/rotation.hpp"

namespace pivot::vision {

namespace {

constexpr int kMaxTagId = 586;  // tag36h11 has 587 codes

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Angle (rad) of the rotation A^T B, from the trace (clamped), robust enough at the degrees
// the thresholds live at.
double rotation_angle(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) noexcept {
  const double c = 0.5 * ((A.transpose() * B).trace() - 1.0);
  return std::acos(std::clamp(c, -1.0, 1.0));
}

// Nearest rotation (Frobenius) to M: the chordal L2 mean when M = Σ w_i R_i.
Eigen::Matrix3d project_to_rotation(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity() + model::skew(w);
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

}  // namespace

// ---- layout, cameras, settings ------------------------------------------------------------------

Eigen::Matrix3d BoxTag::R_body_tag() const noexcept {
  Eigen::Matrix3d R;
  R.col(0) = right_body;
  R.col(1) = -up_body;
  R.col(2) = -normal_body();
  return R;
}

std::array<Eigen::Vector3d, 4> BoxTag::corners_body() const noexcept {
  const Eigen::Matrix3d R = R_body_tag();
  std::array<Eigen::Vector3d, 4> corners = tag_corners_tag_frame(size_m);
  for (auto& c : corners) c = center_body + R * c;
  return corners;
}

BoxTagLayout::BoxTagLayout(std::vector<BoxTag> tags)
    : tags_(std::move(tags)), index_of_id_(kMaxTagId + 1, -1) {
  if (tags_.empty()) throw_invalid_argument("layout", "expected at least one tag");
  for (std::size_t i = 0; i < tags_.size(); ++i) {
    const BoxTag& t = tags_[i];
    const std::string where = "layout: tag " + to_text(t.tag_id) + " (entry " + to_text(i) + ")";
    if (!(t.tag_id >= 0 && t.tag_id <= kMaxTagId)) {
      throw_invalid_argument(where, "tag36h11 ids lie in 0.." + to_text(kMaxTagId));
    }
    if (index_of_id_[t.tag_id] >= 0) throw_invalid_argument(where, "the id appears twice");
    if (!(t.center_body.allFinite() && t.right_body.allFinite() && t.up_body.allFinite())) {
      throw_invalid_argument(where, "contains NaN or Inf");
    }
    if (!(std::abs(t.right_body.norm() - 1.0) < 1e-6 && std::abs(t.up_body.norm() - 1.0) < 1e-6)) {
      throw_invalid_argument(where, "right_body and up_body must be unit vectors");
    }
    if (!(std::abs(t.right_body.dot(t.up_body)) < 1e-6)) {
      throw_invalid_argument(where, "right_body and up_body must be perpendicular");
    }
    check(std::isfinite(t.size_m) && t.size_m > 0.0, where, "size_m", t.size_m, "> 0 (m)");
    index_of_id_[t.tag_id] = static_cast<int>(i);
  }
}

const BoxTag* BoxTagLayout::find(int tag_id) const noexcept {
  if (tag_id < 0 || tag_id >= static_cast<int>(index_of_id_.size())) return nullptr;
  const int i = index_of_id_[tag_id];
  return i < 0 ? nullptr : &tags_[i];
}

void CameraModel::validate() const {
  intrinsics.validate();
  const Eigen::Matrix4d& T = T_camera_world.matrix();
  if (!T.allFinite()) throw_invalid_argument("camera", "T_camera_world contains NaN or Inf");
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 &&
        R.determinant() > 0.0)) {
    throw_invalid_argument("camera", "T_camera_world's rotation is not a rotation (expected "
                                     "R^T R = I, det R = 1)");
  }
  if (!((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() < 1e-9)) {
    throw_invalid_argument("camera", "T_camera_world's last row must be [0, 0, 0, 1]");
  }
  const bool unset = width == 0 && height == 0;
  if (!(unset || (width > 0 && height > 0 && width <= 16384 && height <= 16384))) {
    throw_invalid_argument("camera", "width x height = " + to_text(width) + " x " +
                                         to_text(height) +
                                         " pixels, expected both in 1..16384 (the size the "
                                         "intrinsics are for), or both 0");
  }
}

void CameraModel::check_image(const ImageView& image, const std::string& name) const {
  if (width == 0 && height == 0) return;
  if (!(image.width == width && image.height == height)) {
    throw_invalid_argument(name, "expected width x height = " + to_text(width) + " x " +
                                     to_text(height) +
                                     " pixels (the size its camera's intrinsics are for), got " +
                                     to_text(image.width) + " x " + to_text(image.height));
  }
}

void FusionSettings::validate() const {
  const char* where = "pivot::vision::FusionSettings";
  check(std::isfinite(max_orientation_deviation_rad) && max_orientation_deviation_rad > 0.0,
        where, "max_orientation_deviation_rad", max_orientation_deviation_rad, "> 0 (rad)");
  check(std::isfinite(max_position_deviation_m) && max_position_deviation_m > 0.0, where,
        "max_position_deviation_m", max_position_deviation_m, "> 0 (m)");
  check(std::isfinite(min_view_cos) && min_view_cos >= 0.0 && min_view_cos < 1.0, where,
        "min_view_cos", min_view_cos, "in [0, 1)");
  check(refine_iterations >= 0 && refine_iterations <= 100, where, "refine_iterations",
        refine_iterations, "in 0..100");
  check(std::isfinite(max_reprojection_rms_px) && max_reprojection_rms_px > 0.0, where,
        "max_reprojection_rms_px", max_reprojection_rms_px, "> 0 (px)");
  check(std::isfinite(corner_std_px) && corner_std_px > 0.0, where, "corner_std_px",
        corner_std_px, "> 0 (px)");
  check(max_orientation_std_rad > 0.0, where, "max_orientation_std_rad", max_orientation_std_rad,
        "> 0 (rad; infinity: no limit)");
}

// ---- fusion -------------------------------------------------------------------------------------

int fuse_box_poses(std::vector<TagObservation>& obs, const FusionSettings& settings,
                   Eigen::Matrix3d& R_world_box, Eigen::Vector3d& t_world_box) {
  for (auto& o : obs) {
    o.inlier = false;
    o.used_alternative = false;
  }
  auto close_to = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                      const Eigen::Matrix3d& R0, const Eigen::Vector3d& t0) {
    return rotation_angle(R, R0) <= settings.max_orientation_deviation_rad &&
           (t - t0).norm() <= settings.max_position_deviation_m;
  };
  auto supports = [&](const TagObservation& o, const Eigen::Matrix3d& R0,
                      const Eigen::Vector3d& t0) {
    return close_to(o.R_world_box, o.t_world_box, R0, t0) ||
           (o.has_alternative && close_to(o.R_world_box_alt, o.t_world_box_alt, R0, t0));
  };
  // Reference: the observation with the largest weight of others within the thresholds of it
  // (either planar solution counts: a consensus, robust to up to half the weight being wrong);
  // ties go to the weighted medoid of the orientations.
  int best = -1;
  double best_support = -1.0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (!(obs[i].weight > 0.0)) continue;
    double support = 0.0, cost = 0.0;
    for (const auto& o : obs) {
      if (!(o.weight > 0.0)) continue;
      if (supports(o, obs[i].R_world_box, obs[i].t_world_box)) support += o.weight;
      cost += o.weight * rotation_angle(obs[i].R_world_box, o.R_world_box);
    }
    if (support > best_support * (1.0 + 1e-9) ||
        (support >= best_support * (1.0 - 1e-9) && cost < best_cost)) {
      best_support = support;
      best_cost = cost;
      best = static_cast<int>(i);
    }
  }
  if (best < 0) return 0;
  const Eigen::Matrix3d R_ref = obs[best].R_world_box;
  const Eigen::Vector3d t_ref = obs[best].t_world_box;

  // Inliers against the reference; the planar ambiguity resolved towards it. Then once more
  // against the inliers' mean (the medoid is one observation, the mean is better).
  Eigen::Matrix3d R_mean = R_ref;
  Eigen::Vector3d t_mean = t_ref;
  int inliers = 0;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix3d R_sum = Eigen::Matrix3d::Zero();
    Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
    double w_sum = 0.0;
    int n = 0;
    for (auto& o : obs) {
      if (!(o.weight > 0.0)) continue;
      if (pass == 0 && o.has_alternative &&
          rotation_angle(o.R_world_box_alt, R_mean) < rotation_angle(o.R_world_box, R_mean)) {
        std::swap(o.R_world_box, o.R_world_box_alt);
        std::swap(o.t_world_box, o.t_world_box_alt);
        o.used_alternative = !o.used_alternative;
      }
      o.inlier = close_to(o.R_world_box, o.t_world_box, R_mean, t_mean);
      if (!o.inlier) continue;
      R_sum += o.weight * o.R_world_box;
      t_sum += o.weight * o.t_world_box;
      w_sum += o.weight;
      ++n;
    }
    if (n == 0) break;  // the mean of pass 0 left everything out: keep pass 0's answer
    R_mean = project_to_rotation(R_sum);
    t_mean = t_sum / w_sum;
    inliers = n;
    R_world_box = R_mean;
    t_world_box = t_mean;
  }
  return inliers;
}

// ---- refinement ---------------------------------------------------------------------------------

double reprojection_rms(const std::vector<TagObservation>& obs,
                        const std::vector<CameraModel>& cameras, const BoxTagLayout& layout,
                        const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int camera) {
  double sum = 0.0;
  int n = 0;
  for (const auto& o : obs) {
    const BoxTag* tag = layout.find(o.tag_id);
    if (!o.inlier || tag == nullptr || (camera >= 0 && o.camera != camera)) continue;
    const CameraModel& cam = cameras[static_cast<std::size_t>(o.camera)];
    const auto corners = tag->corners_body();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d pc = cam.T_camera_world * (R * corners[k] + t);
      if (pc.z() <= 1e-9) return std::numeric_limits<double>::infinity();
      const Eigen::Vector2d uv(cam.intrinsics.fx * pc.x() / pc.z() + cam.intrinsics.cx,
                               cam.intrinsics.fy * pc.y() / pc.z() + cam.intrinsics.cy);
      sum += (uv - o.corners_px[k]).squaredNorm();
      ++n;
    }
  }
  return n == 0 ? 0.0 : std::sqrt(sum / n);
}

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Gauss–Newton normal equations of the inliers' reprojection error at (R, t), in every camera or
// in `camera` (>= 0) only: H = Σ w JᵀJ, g = Σ w Jᵀr for the perturbation R <- exp(δθ) R,
// t <- t + δt (world frame), x = [δt; δθ]. False if a corner is behind its camera.
bool normal_equations(const std::vector<TagObservation>& obs,
                      const std::vector<CameraModel>& cameras, const BoxTagLayout& layout,
                      const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int camera, Matrix6d& H,
                      Vector6d& g) {
  H.setZero();
  g.setZero();
  for (const auto& o : obs) {
    const BoxTag* tag = layout.find(o.tag_id);
    if (!o.inlier || tag == nullptr || (camera >= 0 && o.camera != camera)) continue;
    const CameraModel& cam = cameras[static_cast<std::size_t>(o.camera)];
    const Eigen::Matrix3d R_cw = cam.T_camera_world.linear();
    const double fx = cam.intrinsics.fx, fy = cam.intrinsics.fy;
    const auto corners = tag->corners_body();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d rotated = R * corners[k];
      const Eigen::Vector3d pc = cam.T_camera_world * (rotated + t);
      if (pc.z() <= 1e-9) return false;
      const double iz = 1.0 / pc.z();
      const Eigen::Vector2d r(fx * pc.x() * iz + cam.intrinsics.cx - o.corners_px[k].x(),
                              fy * pc.y() * iz + cam.intrinsics.cy - o.corners_px[k].y());
      Eigen::Matrix<double, 2, 3> d_uv_d_pc;
      d_uv_d_pc << fx * iz, 0, -fx * pc.x() * iz * iz, 0, fy * iz, -fy * pc.y() * iz * iz;
      Eigen::Matrix<double, 2, 6> J;
      J.leftCols<3>() = d_uv_d_pc * R_cw;
      J.rightCols<3>() = -d_uv_d_pc * R_cw * model::skew(rotated);
      H.noalias() += o.view_cos * J.transpose() * J;
      g.noalias() += o.view_cos * J.transpose() * r;
    }
  }
  H.diagonal().array() += 1e-9 * (1.0 + H.diagonal().array());  // keep it positive definite
  return true;
}

}  // namespace

double refine_box_pose(const std::vector<TagObservation>& obs,
                       const std::vector<CameraModel>& cameras, const BoxTagLayout& layout,
                       int iterations, Eigen::Matrix3d& R_world_box, Eigen::Vector3d& t_world_box,
                       int camera, bool translation_only) {
  Eigen::Matrix3d R = R_world_box;
  Eigen::Vector3d t = t_world_box;
  double rms = reprojection_rms(obs, cameras, layout, R, t, camera);
  const double rms0 = rms;
  Matrix6d H;
  Vector6d g;
  for (int it = 0; it < iterations; ++it) {
    if (!normal_equations(obs, cameras, layout, R, t, camera, H, g)) return rms0;
    Vector6d dx = Vector6d::Zero();
    if (translation_only) {
      dx.head<3>() = -H.topLeftCorner<3, 3>().ldlt().solve(g.head<3>());
    } else {
      dx = -H.ldlt().solve(g);
    }
    if (!dx.allFinite()) break;
    const Eigen::Matrix3d R_new = exp_so3(dx.tail<3>()) * R;
    const Eigen::Vector3d t_new = t + dx.head<3>();
    const double rms_new = reprojection_rms(obs, cameras, layout, R_new, t_new, camera);
    if (!(rms_new < rms)) break;
    const bool converged = dx.norm() < 1e-10;
    R = R_new;
    t = t_new;
    rms = rms_new;
    if (converged) break;
  }
  if (rms < rms0) {
    R_world_box = project_to_rotation(R);
    t_world_box = t;
  }
  return std::min(rms, rms0);
}

bool orientation_information(const std::vector<TagObservation>& obs,
                             const std::vector<CameraModel>& cameras, const BoxTagLayout& layout,
                             const Eigen::Matrix3d& R_world_box,
                             const Eigen::Vector3d& t_world_box, int camera,
                             Eigen::Matrix3d& information) {
  Matrix6d H;
  Vector6d g;
  if (!normal_equations(obs, cameras, layout, R_world_box, t_world_box, camera, H, g)) {
    return false;
  }
  // The translation is the camera's own nuisance: marginalised out (the Schur complement).
  information = H.bottomRightCorner<3, 3>() -
                H.bottomLeftCorner<3, 3>() *
                    H.topLeftCorner<3, 3>().ldlt().solve(H.topRightCorner<3, 3>());
  information = 0.5 * (information + information.transpose()).eval();
  return information.allFinite();
}

// ---- BoxPoseEstimator ---------------------------------------------------------------------------

BoxPoseEstimator::BoxPoseEstimator(BoxTagLayout layout, std::vector<CameraModel> cameras,
                                   const BoxEstimatorSettings& settings)
    : layout_(std::move(layout)),
      cameras_(std::move(cameras)),
      settings_(settings),
      detector_(settings.detector),
      detections_(cameras_.size()) {
  settings_.validate();
  if (cameras_.empty()) throw_invalid_argument("cameras", "expected at least one camera");
  if (layout_.tags().empty()) throw_invalid_argument("layout", "expected at least one tag");
  for (std::size_t i = 0; i < cameras_.size(); ++i) {
    try {
      cameras_[i].validate();
    } catch (const std::invalid_argument& e) {
      throw_invalid_argument("cameras[" + to_text(i) + "]", e.what());
    }
  }
}

BoxPoseEstimate BoxPoseEstimator::estimate(const std::vector<ImageView>& images,
                                           double timestamp_s) {
  BoxPoseEstimate out;
  estimate(images.data(), images.size(), timestamp_s, out);
  return out;
}

double BoxPoseEstimator::refine(Eigen::Matrix3d& R, Eigen::Vector3d& t,
                                Eigen::Matrix3d& information) const {
  const FusionSettings& f = settings_.fusion;
  if (!f.refine || !f.refine_per_camera) {
    const double rms =
        f.refine ? refine_box_pose(observations_, cameras_, layout_, f.refine_iterations, R, t)
                 : reprojection_rms(observations_, cameras_, layout_, R, t);
    if (!orientation_information(observations_, cameras_, layout_, R, t, -1, information)) {
      information.setZero();
    }
    return rms;
  }
  // Each camera's own fit from the fused pose. Their orientations are combined in the tangent
  // space at the fused pose, each weighted by its information with that camera's translation
  // marginalised out: a camera that sees one tag from the front knows the turn about its axis
  // well and the tilts poorly, and says so. The error reported is each camera's at its own fit
  // (how well the tags were found), not the cameras' disagreement (their calibration error).
  const Eigen::Matrix3d R0 = R;
  Eigen::Matrix3d info_sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  double squared_sum = 0.0;
  int corners = 0;
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    const int camera = static_cast<int>(c);
    int n = 0;
    for (const auto& o : observations_) {
      if (o.inlier && o.camera == camera) n += 4;
    }
    if (n == 0) continue;
    Eigen::Matrix3d R_c = R0, info_c;
    Eigen::Vector3d t_c = t;
    const double rms =
        refine_box_pose(observations_, cameras_, layout_, f.refine_iterations, R_c, t_c, camera);
    if (!orientation_information(observations_, cameras_, layout_, R_c, t_c, camera, info_c)) {
      continue;
    }
    info_sum += info_c;
    weighted += info_c * model::log_rotation(R_c * R0.transpose());
    squared_sum += n * rms * rms;
    corners += n;
  }
  information = info_sum;
  if (corners == 0) return reprojection_rms(observations_, cameras_, layout_, R, t);
  const Eigen::Vector3d turn = info_sum.ldlt().solve(weighted);
  if (turn.allFinite()) R = project_to_rotation(exp_so3(turn) * R0);
  // The position from every camera at once, the orientation held: the cameras' rays cross
  // better than one camera's depth.
  refine_box_pose(observations_, cameras_, layout_, f.refine_iterations, R, t, -1, true);
  return std::sqrt(squared_sum / corners);
}

void BoxPoseEstimator::estimate(const ImageView* images, std::size_t count, double timestamp_s,
                                BoxPoseEstimate& out) {
  if (count != cameras_.size()) {
    throw_invalid_argument("images", "expected one image per camera (" + to_text(cameras_.size()) +
                                         "), got " + to_text(count));
  }
  for (std::size_t c = 0; c < count; ++c) {
    const std::string name = "images[" + to_text(c) + "]";
    images[c].validate(name.c_str());
    cameras_[c].check_image(images[c], name);
  }
  if (!std::isfinite(timestamp_s)) {
    throw_invalid_argument("timestamp_s", "expected the frame set's time (finite, s), got " +
                                              to_text(timestamp_s));
  }
  const auto t0 = std::chrono::steady_clock::now();
  out = BoxPoseEstimate{};
  out.timestamp_s = timestamp_s;
  observations_.clear();

  // Stage 1: detections -> per-tag box poses.
  double detect_s = 0.0;
  for (std::size_t c = 0; c < count; ++c) {
    const auto td = std::chrono::steady_clock::now();
    detector_.detect(images[c], detections_[c]);
    detect_s += seconds_since(td);
    const CameraModel& cam = cameras_[c];
    const Eigen::Isometry3d T_world_camera = cam.T_camera_world.inverse();
    for (const TagDetection& det : detections_[c]) {
      const BoxTag* tag = layout_.find(det.id);
      if (tag == nullptr) continue;
      std::array<Eigen::Matrix3d, 2> R_ct;
      std::array<Eigen::Vector3d, 2> t_ct;
      std::array<double, 2> rms{};
      const int n = estimate_tag_pose_candidates(cam.intrinsics, tag->size_m, det, R_ct, t_ct, rms);
      if (n == 0) continue;
      TagObservation o;
      o.camera = static_cast<int>(c);
      o.tag_id = det.id;
      o.corners_px = det.corners_px;
      o.area_px2 = det.area_px2;
      // Outward normal = −tag z; the ray from the tag to the camera = −t.
      const Eigen::Vector3d normal_cam = -R_ct[0].col(2);
      o.view_cos = normal_cam.dot(-t_ct[0].normalized());
      if (o.view_cos < settings_.fusion.min_view_cos) continue;
      o.weight = o.area_px2 * o.view_cos;
      // T_world_box = T_world_camera · T_camera_tag · T_tag_body.
      const Eigen::Matrix3d R_bt = tag->R_body_tag();
      for (int k = 0; k < n; ++k) {
        const Eigen::Matrix3d R_wt = T_world_camera.linear() * R_ct[k];
        const Eigen::Vector3d t_wt = T_world_camera * t_ct[k];
        const Eigen::Matrix3d R_wb = R_wt * R_bt.transpose();
        const Eigen::Vector3d t_wb = t_wt - R_wb * tag->center_body;
        if (k == 0) {
          o.R_world_box = R_wb;
          o.t_world_box = t_wb;
        } else {
          o.has_alternative = true;
          o.R_world_box_alt = R_wb;
          o.t_world_box_alt = t_wb;
        }
      }
      observations_.push_back(o);
    }
  }
  out.detect_time_s = detect_s;

  // Stage 2 and 3.
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  const int inliers = fuse_box_poses(observations_, settings_.fusion, R, t);
  if (inliers > 0) {
    Eigen::Matrix3d information;
    out.reprojection_rms_px = refine(R, t, information);
    // The orientation's covariance: corner_std_px² over its information; its largest axis.
    const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(
                                information, Eigen::EigenvaluesOnly)
                                .eigenvalues()
                                .minCoeff();
    out.orientation_std_rad = smallest > 0.0 ? settings_.fusion.corner_std_px / std::sqrt(smallest)
                                             : std::numeric_limits<double>::infinity();
    std::vector<bool> seen(cameras_.size(), false);
    for (const auto& o : observations_) {
      if (o.inlier) {
        ++out.tags_used;
        seen[static_cast<std::size_t>(o.camera)] = true;
      } else {
        ++out.tags_rejected;
      }
    }
    out.cameras_used = static_cast<int>(std::count(seen.begin(), seen.end(), true));
    out.position_world = t;
    out.quaternion_xyzw = model::quaternion_from_rotation(R);
    out.euler_rpy = model::euler_from_rotation(R);
    out.valid = out.reprojection_rms_px <= settings_.fusion.max_reprojection_rms_px &&
                out.orientation_std_rad <= settings_.fusion.max_orientation_std_rad;
  } else {
    out.tags_rejected = static_cast<int>(observations_.size());
  }
  out.total_time_s = seconds_since(t0);
}

}  // namespace pivot::vision
