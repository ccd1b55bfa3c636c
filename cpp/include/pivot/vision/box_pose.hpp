#pragma once
// pivot::vision::BoxPoseEstimator — the box's pose in the world from AprilTags on its faces seen
// by fixed, calibrated cameras (docs/vision.md).
//
// Frames: a tag on a face has x = right_body, y = −up_body, z = −normal_body (into the box), the
// apriltag convention seen from outside (python/pivotcpp/sim/tags.py). A camera is the OpenCV
// camera (x right, y down, z forward) with pinhole intrinsics K and the world → camera transform
// T_camera_world. Euler angles are [roll, pitch, yaw] with R = Rz(yaw) Ry(pitch) Rx(roll) and
// quaternions (x, y, z, w), as everywhere in pivotcpp (pivot/model/rotation.hpp).
//
// The estimate of one frame set (one image per camera), in three stages:
//   1. per camera and tag: detection, the tag's pose (IPPE, both planar solutions kept), the box
//      pose it implies, a weight w = (tag area in px²) · cos(viewing angle);
//   2. fusion (fuse_box_poses): the reference is the observation with the most weight within
//      max_orientation_deviation_rad and max_position_deviation_m of it (a consensus; ties to the
//      weighted medoid of the orientations); a tag whose primary solution is far from it but
//      whose alternative is close switches to it (the planar ambiguity); tags beyond the
//      thresholds are outliers; the inliers' weighted mean (chordal mean of the rotations, then
//      once more against that mean) is the fused pose;
//   3. refinement (refine_box_pose): Gauss–Newton on the reprojection error of the inlier
//      corners, started from the fused pose (kept only if it lowers the error): each camera on
//      its own, the cameras' orientations averaged (weighted by their information), then the
//      position fitted to every camera with that orientation held (refine_per_camera, the
//      default); or every camera at once.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "pivot/model/rotation.hpp"
#include "pivot/vision/tag_detector.hpp"

namespace pivot::vision {

/// One tag on the box, in the box's body frame (metres).
struct BoxTag {
  int tag_id = -1;
  Eigen::Vector3d center_body = Eigen::Vector3d::Zero();  ///< tag centre (on the face)
  Eigen::Vector3d right_body = Eigen::Vector3d::UnitY();  ///< tag x
  Eigen::Vector3d up_body = Eigen::Vector3d::UnitZ();     ///< −tag y
  double size_m = 0.0;                                    ///< black border edge

  /// Outward normal = right × up (= −tag z).
  Eigen::Vector3d normal_body() const noexcept { return right_body.cross(up_body); }
  /// Columns: tag x, y, z in body coordinates.
  Eigen::Matrix3d R_body_tag() const noexcept;
  /// The four corners in detection order (apriltag's p[0..3]), body frame.
  std::array<Eigen::Vector3d, 4> corners_body() const noexcept;
};

/// The tags on the box; validated once (ids in 0..586 and unique, right ⟂ up, unit, size > 0).
class BoxTagLayout {
 public:
  BoxTagLayout() = default;
  explicit BoxTagLayout(std::vector<BoxTag> tags);

  const std::vector<BoxTag>& tags() const noexcept { return tags_; }
  /// The tag with this id, or nullptr.
  const BoxTag* find(int tag_id) const noexcept;

 private:
  std::vector<BoxTag> tags_;
  std::vector<int> index_of_id_;  // id -> index into tags_, -1 if absent
};

/// A calibrated camera: intrinsics and the world → OpenCV camera transform.
struct CameraModel {
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d T_camera_world = Eigen::Isometry3d::Identity();
  /// The image size the intrinsics are for, pixels; images of another size are refused (their
  /// poses would be silently wrong). Both 0: any size (not checked).
  int width = 0;
  int height = 0;

  /// Throws std::invalid_argument (bad intrinsics, non-rigid T_camera_world, a size that is
  /// not both 0 or both in 1..16384).
  void validate() const;
  /// Throws std::invalid_argument naming `name` if `image` is not width × height (when set).
  void check_image(const ImageView& image, const std::string& name) const;
};

/// How per-tag poses are fused; validate() throws std::invalid_argument naming the field.
struct FusionSettings {
  double max_orientation_deviation_rad = 0.0873;  ///< 5°: farther from the reference = outlier
  double max_position_deviation_m = 0.02;
  /// Tags seen more obliquely than acos(min_view_cos) from their normal are not used (their
  /// corners are poorly localised). 0.15 ≈ 81°.
  double min_view_cos = 0.15;
  bool refine = true;  ///< stage 3, the reprojection refinement
  int refine_iterations = 10;
  /// Stage 3 camera by camera, the cameras' refined orientations averaged (each weighted by its
  /// information, orientation_information) and the position fitted to every camera with it
  /// held, instead of one fit of both to every camera at once. A camera whose
  /// calibrated pose is a millimetre off its true one sees the box shifted, not turned; one
  /// rigid fit to several such cameras turns the box to reconcile them (0.4–0.8° here where
  /// each camera alone is within 0.3°, docs/vision.md).
  bool refine_per_camera = true;
  /// An estimate whose final reprojection RMS exceeds this is reported invalid.
  double max_reprojection_rms_px = 3.0;
  /// The standard deviation of a detected corner's position (px, each image axis): scales the
  /// orientation's information into BoxPoseEstimate::orientation_std_rad.
  double corner_std_px = 0.5;
  /// An estimate whose orientation_std_rad exceeds this is reported invalid: e.g. one small tag
  /// seen from the front, whose tilts are poorly determined (docs/vision.md).
  double max_orientation_std_rad = model::deg_to_rad(1.5);

  void validate() const;
};

/// One tag in one camera and the box pose it implies.
struct TagObservation {
  int camera = 0;
  int tag_id = -1;
  std::array<Eigen::Vector2d, 4> corners_px{};
  double area_px2 = 0.0;
  double view_cos = 1.0;  ///< cos of the angle between the tag's normal and the ray to the camera
  double weight = 0.0;    ///< area_px2 · view_cos (set by the estimator; any w > 0 for fusion)
  Eigen::Matrix3d R_world_box = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_world_box = Eigen::Vector3d::Zero();
  /// The other planar (IPPE) solution, if any.
  bool has_alternative = false;
  Eigen::Matrix3d R_world_box_alt = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_world_box_alt = Eigen::Vector3d::Zero();
  bool inlier = false;            ///< set by fuse_box_poses
  bool used_alternative = false;  ///< set by fuse_box_poses
};

/// The box's pose from one frame set.
struct BoxPoseEstimate {
  bool valid = false;
  double timestamp_s = 0.0;  ///< the frame set's time stamp
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  Eigen::Vector4d quaternion_xyzw = Eigen::Vector4d(0, 0, 0, 1);
  Eigen::Vector3d euler_rpy = Eigen::Vector3d::Zero();  ///< [roll, pitch, yaw], rad
  int tags_used = 0;      ///< inlier (camera, tag) pairs
  int tags_rejected = 0;  ///< outliers (too oblique ones are not counted)
  int cameras_used = 0;   ///< cameras with at least one inlier
  double reprojection_rms_px = 0.0;
  /// The orientation's standard deviation about its worst-determined axis, rad:
  /// FusionSettings::corner_std_px over the square root of the orientation's information
  /// (orientation_information; per camera: their sum). Infinite: undetermined.
  double orientation_std_rad = 0.0;
  double detect_time_s = 0.0;  ///< detection (incl. grey conversion), all cameras
  double total_time_s = 0.0;   ///< detection + poses + fusion + refinement
};

/// Stage 2: fuses `observations` (weights > 0) into R_world_box, t_world_box; marks inliers.
/// Returns the number of inliers (0: nothing usable, R and t untouched).
int fuse_box_poses(std::vector<TagObservation>& observations, const FusionSettings& settings,
                   Eigen::Matrix3d& R_world_box, Eigen::Vector3d& t_world_box);

/// Stage 3: Gauss–Newton on the reprojection error of the inliers' corners, from (R, t): in every
/// camera, or only in camera `camera` (>= 0); translation_only: R is held. Residuals of a tag are
/// weighted by its view_cos. Returns the final RMS reprojection error (px) of the returned pose;
/// (R, t) are left unchanged if the refinement does not lower it.
double refine_box_pose(const std::vector<TagObservation>& observations,
                       const std::vector<CameraModel>& cameras, const BoxTagLayout& layout,
                       int iterations, Eigen::Matrix3d& R_world_box, Eigen::Vector3d& t_world_box,
                       int camera = -1, bool translation_only = false);

/// The information (inverse covariance, px⁻² rad⁻² up to the corners' noise) of the box's
/// orientation seen by camera `camera` (>= 0; or every camera) at (R, t), in the world frame of
/// the perturbation R <- exp(δθ) R, with the translation marginalised out (the Schur complement
/// of the Gauss–Newton normal matrix). False if a corner is behind its camera.
bool orientation_information(const std::vector<TagObservation>& observations,
                             const std::vector<CameraModel>& cameras, const BoxTagLayout& layout,
                             const Eigen::Matrix3d& R_world_box,
                             const Eigen::Vector3d& t_world_box, int camera,
                             Eigen::Matrix3d& information);

/// RMS reprojection error (px) of the inliers' corners at a box pose: in every camera, or only
/// in camera `camera` (>= 0).
double reprojection_rms(const std::vector<TagObservation>& observations,
                        const std::vector<CameraModel>& cameras, const BoxTagLayout& layout,
                        const Eigen::Matrix3d& R_world_box, const Eigen::Vector3d& t_world_box,
                        int camera = -1);

struct BoxEstimatorSettings {
  TagDetectorSettings detector;
  FusionSettings fusion;

  void validate() const {
    detector.validate();
    fusion.validate();
  }
};

/// Detection + fusion + refinement for a fixed set of cameras and a box layout. Holds one
/// TagDetector (not thread-safe: one estimator per thread).
class BoxPoseEstimator {
 public:
  /// Throws std::invalid_argument for an empty camera list, invalid cameras or settings.
  BoxPoseEstimator(BoxTagLayout layout, std::vector<CameraModel> cameras,
                   const BoxEstimatorSettings& settings = {});

  /// One image per camera (same order as the cameras). Throws std::invalid_argument for a wrong
  /// number of images, an invalid view, an image whose size is not its camera's width × height or
  /// a time stamp that is not finite; otherwise the outcome is in out.valid.
  void estimate(const ImageView* images, std::size_t count, double timestamp_s,
                BoxPoseEstimate& out);
  BoxPoseEstimate estimate(const std::vector<ImageView>& images, double timestamp_s);

  /// Of the last estimate(): every detection per camera (also tags not in the layout) and the
  /// observations behind the fusion.
  const std::vector<std::vector<TagDetection>>& detections() const noexcept {
    return detections_;
  }
  const std::vector<TagObservation>& observations() const noexcept { return observations_; }

  const BoxTagLayout& layout() const noexcept { return layout_; }
  const std::vector<CameraModel>& cameras() const noexcept { return cameras_; }
  const BoxEstimatorSettings& settings() const noexcept { return settings_; }

 private:
  /// Stage 3 on the inliers of observations_ (FusionSettings::refine, refine_per_camera); returns
  /// the RMS reprojection error (px): of the pose left in (R, t), or, per camera, of each
  /// camera's corners at that camera's own fit; `information` is the orientation's there.
  double refine(Eigen::Matrix3d& R, Eigen::Vector3d& t, Eigen::Matrix3d& information) const;

  BoxTagLayout layout_;
  std::vector<CameraModel> cameras_;
  BoxEstimatorSettings settings_;
  TagDetector detector_;
  std::vector<std::vector<TagDetection>> detections_;
  std::vector<TagObservation> observations_;
};

}  // namespace pivot::vision
