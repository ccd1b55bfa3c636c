// pivot::vision: detection of tag36h11 tags rendered here from the library's own bits (id,
// corner order, sub-pixel corners), zero-copy strided grey and RGB input, the single-tag pose of
// a synthetic projection with a known answer, fusion with an outlier and a planar-ambiguity flip
// on made-up per-tag poses, the box pose from two synthetic cameras, the vision thread delivering
// estimates (fresh / stale) and re-raising a parked error, and argument errors.
#include <gtest/gtest.h>

#include <apriltag.h>
#include <tag36h11.h>

#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "pivot/model/rotation.hpp"
#include "pivot/vision/box_pose.hpp"
#include "pivot/vision/tag_detector.hpp"
#include "pivot/vision/vision_loop.hpp"
#include "test_helpers.hpp"

namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;
using pivot::vision::BoxEstimatorSettings;
using pivot::vision::BoxPoseEstimate;
using pivot::vision::BoxPoseEstimator;
using pivot::vision::BoxTag;
using pivot::vision::BoxTagLayout;
using pivot::vision::CameraIntrinsics;
using pivot::vision::CameraModel;
using pivot::vision::FusionSettings;
using pivot::vision::ImageView;
using pivot::vision::TagDetection;
using pivot::vision::TagDetector;
using pivot::vision::TagObservation;
using pivot::vision::VisionLoop;
using pivot::vision::VisionLoopSettings;

constexpr double kDeg = M_PI / 180.0;
constexpr int kWidth = 640, kHeight = 480;
const CameraIntrinsics kK{600.0, 600.0, 319.5, 239.5};

double angle_between(const Matrix3d& A, const Matrix3d& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle();
}

// The 10×10 tag36h11 bits of `id` (0 black, 255 white, row 0 at the top) from apriltag itself.
std::vector<std::uint8_t> tag_bits(int id) {
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* im = apriltag_to_image(family, id);
  std::vector<std::uint8_t> bits(100);
  for (int r = 0; r < 10; ++r) {
    for (int c = 0; c < 10; ++c) bits[r * 10 + c] = im->buf[r * im->stride + c];
  }
  // image_u8_destroy is not in Debian's libapriltag.so.3 (docs/vision.md, "C++ API"): two frees.
  std::free(im->buf);
  std::free(im);
  tag36h11_destroy(family);
  return bits;
}

// A grey image with background `background`.
struct Grey {
  int width = kWidth, height = kHeight;
  std::vector<std::uint8_t> pixels;
  explicit Grey(std::uint8_t background = 128)
      : pixels(static_cast<std::size_t>(kWidth) * kHeight, background) {}
  ImageView view() const { return {pixels.data(), width, height, 1, width}; }
};

// Paints tag `id` (black edge size_m) at T_camera_tag, 4×4 supersampled: each pixel is inverse-
// mapped through the plane homography H = K [r1 r2 t] onto the tag plane (tag frame x right,
// y down) and the bit under it sampled. Only pixels inside the 10-bit square are painted.
void paint_tag(Grey& img, int id, double size_m, const CameraIntrinsics& K,
               const Isometry3d& T_camera_tag) {
  const auto bits = tag_bits(id);
  const double b = size_m / 8.0;  // one bit, metres
  Matrix3d H;
  H.col(0) = T_camera_tag.linear().col(0);
  H.col(1) = T_camera_tag.linear().col(1);
  H.col(2) = T_camera_tag.translation();
  const Matrix3d Hinv = (K.matrix() * H).inverse();
  constexpr int kSub = 4;
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      int inside = 0, sum = 0;
      for (int sv = 0; sv < kSub; ++sv) {
        for (int su = 0; su < kSub; ++su) {
          const Vector3d q = Hinv * Vector3d(u - 0.5 + (su + 0.5) / kSub,
                                             v - 0.5 + (sv + 0.5) / kSub, 1.0);
          if (q.z() <= 0) continue;
          const double x = q.x() / q.z(), y = q.y() / q.z();
          const int col = static_cast<int>(std::floor(x / b + 5.0));
          const int row = static_cast<int>(std::floor(y / b + 5.0));
          if (col < 0 || col >= 10 || row < 0 || row >= 10) continue;
          ++inside;
          sum += bits[row * 10 + col];
        }
      }
      if (inside == 0) continue;
      auto& p = img.pixels[static_cast<std::size_t>(v) * img.width + u];
      const int outside = kSub * kSub - inside;
      p = static_cast<std::uint8_t>((sum + outside * p) / (kSub * kSub));
    }
  }
}

Vector2d project(const CameraIntrinsics& K, const Vector3d& p) {
  return {K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy};
}

Isometry3d pose(const Matrix3d& R, const Vector3d& t) {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Matrix3d rot(double angle, const Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// ---- detection ----------------------------------------------------------------------------------

TEST(VisionDetector, FindsASyntheticTagWithItsIdAndCornerOrder) {
  Grey img;
  const double size = 0.08;
  const Isometry3d T = pose(Matrix3d::Identity(), Vector3d(0.01, -0.02, 0.5));  // facing us
  paint_tag(img, 7, size, kK, T);
  TagDetector detector;
  const auto dets = detector.detect(img.view());
  ASSERT_EQ(dets.size(), 1u);
  const TagDetection& d = dets[0];
  EXPECT_EQ(d.id, 7);
  EXPECT_EQ(d.hamming, 0);
  EXPECT_GT(d.decision_margin, 50.0);
  // apriltag's order: p[0] = (−s, +s) bottom-left, p[1] bottom-right, p[2] top-right, p[3]
  // top-left in the image (y down), and each corner at its projection within a fraction of a px.
  const auto corners = pivot::vision::tag_corners_tag_frame(size);
  for (int k = 0; k < 4; ++k) {
    const Vector2d expected = project(kK, T * corners[k]);
    EXPECT_LT((d.corners_px[k] - expected).norm(), 0.3) << "corner " << k;
  }
  EXPECT_LT(d.corners_px[0].x(), d.center_px.x());
  EXPECT_GT(d.corners_px[0].y(), d.center_px.y());
  EXPECT_GT(d.corners_px[2].x(), d.center_px.x());
  EXPECT_LT(d.corners_px[2].y(), d.center_px.y());
  EXPECT_LT((d.center_px - project(kK, T.translation())).norm(), 0.3);
  const double edge_px = kK.fx * size / 0.5;
  EXPECT_NEAR(d.area_px2, edge_px * edge_px, 0.05 * edge_px * edge_px);
}

TEST(VisionDetector, StridedGreyAndRgbGiveTheSameCorners) {
  Grey img;
  paint_tag(img, 3, 0.08, kK, pose(rot(25 * kDeg, {1, 0.3, 0}), Vector3d(0, 0, 0.6)));
  TagDetector detector;
  const auto plain = detector.detect(img.view());
  ASSERT_EQ(plain.size(), 1u);
  // Rows 704 bytes apart (a view into a wider buffer): used in place.
  const int stride = kWidth + 64;
  std::vector<std::uint8_t> wide(static_cast<std::size_t>(stride) * kHeight, 0);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(kWidth) * kHeight * 3);
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      const std::uint8_t g = img.pixels[static_cast<std::size_t>(r) * kWidth + c];
      wide[static_cast<std::size_t>(r) * stride + c] = g;
      for (int ch = 0; ch < 3; ++ch) rgb[(static_cast<std::size_t>(r) * kWidth + c) * 3 + ch] = g;
    }
  }
  const auto strided = detector.detect(ImageView{wide.data(), kWidth, kHeight, 1, stride});
  const auto colour = detector.detect(ImageView{rgb.data(), kWidth, kHeight, 3, kWidth * 3});
  ASSERT_EQ(strided.size(), 1u);
  ASSERT_EQ(colour.size(), 1u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_LT((strided[0].corners_px[k] - plain[0].corners_px[k]).norm(), 1e-9);
    EXPECT_LT((colour[0].corners_px[k] - plain[0].corners_px[k]).norm(), 1e-6);
  }
}

TEST(VisionDetector, NoTagNoDetection) {
  Grey img(200);
  TagDetector detector;
  EXPECT_TRUE(detector.detect(img.view()).empty());
}

TEST(VisionDetector, RejectsBadImagesAndSettings) {
  using pivot::test::throw_message;
  std::vector<std::uint8_t> px(100, 0);
  TagDetector detector;
  EXPECT_NE(throw_message([&] { detector.detect(ImageView{px.data(), 10, 10, 2, 20}); })
                .find("channels"),
            std::string::npos);
  EXPECT_NE(throw_message([&] { detector.detect(ImageView{px.data(), 0, 10, 1, 10}); })
                .find("non-empty"),
            std::string::npos);
  EXPECT_NE(throw_message([&] { detector.detect(ImageView{px.data(), 10, 10, 1, 5}); })
                .find("stride"),
            std::string::npos);
  pivot::vision::TagDetectorSettings s;
  s.decimate = 0.5;
  EXPECT_NE(throw_message([&] { TagDetector bad(s); }).find("decimate"), std::string::npos);
  s = {};
  s.nthreads = 0;
  EXPECT_NE(throw_message([&] { TagDetector bad(s); }).find("nthreads"), std::string::npos);
}

// ---- single-tag pose ----------------------------------------------------------------------------

TEST(VisionTagPose, RecoversAKnownPoseFromItsProjection) {
  const double size = 0.08;
  const Matrix3d R = rot(30 * kDeg, {0.2, 1.0, 0.1});
  const Vector3d t(0.03, -0.02, 0.55);
  // Exact projections first: the solver alone.
  TagDetection exact;
  const auto corners = pivot::vision::tag_corners_tag_frame(size);
  for (int k = 0; k < 4; ++k) exact.corners_px[k] = project(kK, R * corners[k] + t);
  ASSERT_TRUE(pivot::vision::estimate_tag_pose(kK, size, exact));
  EXPECT_LT(angle_between(exact.R_camera_tag, R), 1e-6);
  EXPECT_LT((exact.t_camera_tag - t).norm(), 1e-7);
  EXPECT_LT(exact.reprojection_rms_px, 1e-6);
  // Then through a rendered image and the detector.
  Grey img;
  paint_tag(img, 11, size, kK, pose(R, t));
  TagDetector detector;
  auto dets = detector.detect(img.view());
  ASSERT_EQ(dets.size(), 1u);
  ASSERT_TRUE(pivot::vision::estimate_tag_pose(kK, size, dets[0]));
  EXPECT_LT(angle_between(dets[0].R_camera_tag, R), 1.0 * kDeg);
  EXPECT_LT((dets[0].t_camera_tag - t).norm(), 0.003);
  EXPECT_LT(dets[0].reprojection_rms_px, 0.5);
  EXPECT_FALSE(pivot::vision::estimate_tag_pose(kK, 0.0, dets[0]));
}

// ---- fusion -------------------------------------------------------------------------------------

TagObservation made_up(const Matrix3d& R, const Vector3d& t, double weight, int camera = 0) {
  TagObservation o;
  o.camera = camera;
  o.R_world_box = R;
  o.t_world_box = t;
  o.weight = weight;
  return o;
}

TEST(VisionFusion, RejectsAnOutlierAndAveragesTheRest) {
  const Matrix3d R_true = pivot::model::rotation_from_euler(Vector3d(0.05, -0.1, 0.3));
  const Vector3d t_true(0.1, 0.2, 0.9);
  std::vector<TagObservation> obs;
  // Four good ones, ±0.4° and ±2 mm around the truth, symmetric: their mean is the truth.
  const std::array<Vector3d, 4> axes{Vector3d::UnitX(), -Vector3d::UnitX(), Vector3d::UnitY(),
                                     -Vector3d::UnitY()};
  for (int i = 0; i < 4; ++i) {
    obs.push_back(made_up(rot(0.4 * kDeg, axes[i]) * R_true, t_true + 0.002 * axes[i], 100.0, i));
  }
  // One outlier 20° off with the largest single weight, and one 4 cm off in position.
  obs.push_back(made_up(rot(20 * kDeg, {0, 0, 1}) * R_true, t_true, 250.0));
  obs.push_back(made_up(R_true, t_true + Vector3d(0.04, 0, 0), 50.0));
  Matrix3d R;
  Vector3d t;
  const int inliers = pivot::vision::fuse_box_poses(obs, FusionSettings{}, R, t);
  EXPECT_EQ(inliers, 4);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(obs[i].inlier) << i;
  EXPECT_FALSE(obs[4].inlier);
  EXPECT_FALSE(obs[5].inlier);
  EXPECT_LT(angle_between(R, R_true), 0.01 * kDeg);
  EXPECT_LT((t - t_true).norm(), 1e-9);
}

TEST(VisionFusion, ResolvesThePlanarAmbiguityTowardsTheConsensus) {
  const Matrix3d R_true = rot(10 * kDeg, {0, 0, 1});
  const Vector3d t_true(0, 0, 0.9);
  std::vector<TagObservation> obs{made_up(R_true, t_true, 100.0), made_up(R_true, t_true, 100.0)};
  TagObservation flipped = made_up(rot(15 * kDeg, {1, 0, 0}) * R_true, t_true, 80.0);
  flipped.has_alternative = true;
  flipped.R_world_box_alt = rot(0.2 * kDeg, {1, 0, 0}) * R_true;
  flipped.t_world_box_alt = t_true;
  obs.push_back(flipped);
  Matrix3d R;
  Vector3d t;
  EXPECT_EQ(pivot::vision::fuse_box_poses(obs, FusionSettings{}, R, t), 3);
  EXPECT_TRUE(obs[2].used_alternative);
  EXPECT_TRUE(obs[2].inlier);
  EXPECT_LT(angle_between(R, R_true), 0.1 * kDeg);
}

TEST(VisionFusion, NothingUsableIsZeroInliers) {
  std::vector<TagObservation> obs{made_up(Matrix3d::Identity(), Vector3d::Zero(), 0.0)};
  Matrix3d R = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
  EXPECT_EQ(pivot::vision::fuse_box_poses(obs, FusionSettings{}, R, t), 0);
  obs.clear();
  EXPECT_EQ(pivot::vision::fuse_box_poses(obs, FusionSettings{}, R, t), 0);
}

// ---- the box from two cameras -------------------------------------------------------------------

// A 0.2 m cube with tags on +x (id 0), +y (id 2) and +z (id 4), as python/pivotcpp/sim/tags.py
// lays them out.
BoxTagLayout cube_layout() {
  const double h = 0.1, size = 0.12;
  std::vector<BoxTag> tags(3);
  tags[0] = {0, {h, 0, 0}, {0, 1, 0}, {0, 0, 1}, size};
  tags[1] = {2, {0, h, 0}, {-1, 0, 0}, {0, 0, 1}, size};
  tags[2] = {4, {0, 0, h}, {0, 1, 0}, {-1, 0, 0}, size};
  return BoxTagLayout(tags);
}

// A camera at `eye` looking at `target` (z up), OpenCV frame.
CameraModel look_at(const Vector3d& eye, const Vector3d& target) {
  const Vector3d z = (target - eye).normalized();
  const Vector3d x = z.cross(Vector3d::UnitZ()).normalized();
  const Vector3d y = z.cross(x);
  Matrix3d R_world_camera;
  R_world_camera << x, y, z;
  CameraModel cam;
  cam.intrinsics = kK;
  cam.T_camera_world = pose(R_world_camera, eye).inverse();
  return cam;
}

// Renders every front-facing tag of the layout at box pose T_world_box.
Grey render_box(const BoxTagLayout& layout, const CameraModel& cam, const Isometry3d& T_world_box) {
  Grey img(90);
  for (const BoxTag& tag : layout.tags()) {
    const Isometry3d T_camera_tag =
        cam.T_camera_world * T_world_box * pose(tag.R_body_tag(), tag.center_body);
    const Vector3d normal_cam = -T_camera_tag.linear().col(2);
    if (normal_cam.dot(-T_camera_tag.translation()) <= 0) continue;
    paint_tag(img, tag.tag_id, tag.size_m, cam.intrinsics, T_camera_tag);
  }
  return img;
}

struct BoxScene {
  BoxTagLayout layout = cube_layout();
  std::vector<CameraModel> cameras{look_at({1.0, 0.25, 1.5}, {0, 0, 0.9}),
                                   look_at({0.6, 0.8, 1.4}, {0, 0, 0.9})};
  Isometry3d T_world_box =
      pose(pivot::model::rotation_from_euler(Vector3d(3 * kDeg, -6 * kDeg, 15 * kDeg)),
           Vector3d(0.02, -0.01, 0.9));
  std::vector<Grey> images;
  BoxScene() {
    for (const auto& cam : cameras) images.push_back(render_box(layout, cam, T_world_box));
  }
  std::vector<ImageView> views() const {
    std::vector<ImageView> v;
    for (const auto& im : images) v.push_back(im.view());
    return v;
  }
};

TEST(VisionBoxPose, TwoCamerasGiveTheKnownPose) {
  const BoxScene scene;
  BoxPoseEstimator estimator(scene.layout, scene.cameras);
  const BoxPoseEstimate e = estimator.estimate(scene.views(), 1.5);
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.timestamp_s, 1.5);
  EXPECT_EQ(e.cameras_used, 2);
  EXPECT_GE(e.tags_used, 5);  // +x, +y, +z in both cameras (+y may be oblique in one)
  EXPECT_EQ(e.tags_rejected, 0);
  const Matrix3d R = pivot::model::rotation_from_quaternion(e.quaternion_xyzw);
  EXPECT_LT(angle_between(R, scene.T_world_box.linear()), 0.2 * kDeg);
  EXPECT_LT((e.position_world - scene.T_world_box.translation()).norm(), 0.001);
  const Vector3d euler_true = pivot::model::euler_from_rotation(scene.T_world_box.linear());
  EXPECT_LT((e.euler_rpy - euler_true).cwiseAbs().maxCoeff(), 0.2 * kDeg);
  EXPECT_LT(e.reprojection_rms_px, 0.5);
  EXPECT_GT(e.detect_time_s, 0.0);
  EXPECT_GE(e.total_time_s, e.detect_time_s);
}

// Calibration error: each camera believed 6 mm to one side of where it renders from, the two
// in opposite directions. One camera alone sees the box shifted, not turned; a single rigid fit
// to both turns the box to reconcile them. Refined per camera and averaged, the orientation
// stays at the calibration-free error.
TEST(VisionBoxPose, ACameraPlacedOffShiftsTheBoxButDoesNotTurnIt) {
  const BoxScene scene;
  std::vector<CameraModel> believed = scene.cameras;
  for (std::size_t c = 0; c < believed.size(); ++c) {
    const Vector3d side = believed[c].T_camera_world.linear().row(0).transpose();  // camera x
    const Vector3d eye = believed[c].T_camera_world.inverse().translation();
    const double shift = c == 0 ? 0.006 : -0.006;
    believed[c].T_camera_world =
        pose(believed[c].T_camera_world.linear().transpose(), eye + shift * side).inverse();
  }
  auto rotation_error = [&](bool per_camera) {
    BoxEstimatorSettings settings;
    settings.fusion.refine_per_camera = per_camera;
    BoxPoseEstimator estimator(scene.layout, believed, settings);
    const BoxPoseEstimate e = estimator.estimate(scene.views(), 0.0);
    EXPECT_TRUE(e.valid);
    EXPECT_EQ(e.cameras_used, 2);
    // Per camera, the error reported is each camera's at its own fit: the tags were found well.
    if (per_camera) {
      EXPECT_LT(e.reprojection_rms_px, 0.5);
    }
    return angle_between(pivot::model::rotation_from_quaternion(e.quaternion_xyzw),
                         scene.T_world_box.linear());
  };
  BoxPoseEstimator exact(scene.layout, scene.cameras);
  const double calibrated = angle_between(
      pivot::model::rotation_from_quaternion(exact.estimate(scene.views(), 0.0).quaternion_xyzw),
      scene.T_world_box.linear());
  const double per_camera = rotation_error(true), joint = rotation_error(false);
  EXPECT_LT(per_camera, calibrated + 0.05 * kDeg);
  EXPECT_GT(joint, per_camera + 0.15 * kDeg)
      << "joint " << joint / kDeg << " deg, per camera " << per_camera / kDeg << " deg";
}

TEST(VisionBoxPose, NoTagsIsInvalidAndWrongCountThrows) {
  const BoxScene scene;
  BoxPoseEstimator estimator(scene.layout, scene.cameras);
  const Grey blank(90);
  const BoxPoseEstimate e = estimator.estimate({blank.view(), blank.view()}, 2.0);
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.tags_used, 0);
  EXPECT_NE(pivot::test::throw_message([&] { estimator.estimate({blank.view()}, 0.0); })
                .find("one image per camera (2), got 1"),
            std::string::npos);
}

TEST(VisionBoxPose, RejectsBadLayoutsAndCameras) {
  using pivot::test::throw_message;
  BoxTag a{0, {0.1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 0.1};
  EXPECT_NE(throw_message([&] { BoxTagLayout l({a, a}); }).find("twice"), std::string::npos);
  BoxTag b = a;
  b.up_body = {0, 1, 0};
  EXPECT_NE(throw_message([&] { BoxTagLayout l({b}); }).find("perpendicular"), std::string::npos);
  b = a;
  b.tag_id = 587;
  EXPECT_NE(throw_message([&] { BoxTagLayout l({b}); }).find("0..586"), std::string::npos);
  CameraModel cam;
  cam.intrinsics = kK;
  cam.T_camera_world.linear() *= 2.0;
  EXPECT_NE(throw_message([&] { BoxPoseEstimator e(BoxTagLayout({a}), {cam}); })
                .find("cameras[0]"),
            std::string::npos);
  EXPECT_NE(throw_message([&] { BoxPoseEstimator e(BoxTagLayout({a}), {}); }).find("at least"),
            std::string::npos);
}

// ---- the thread ---------------------------------------------------------------------------------

VisionLoopSettings fast_loop() {
  VisionLoopSettings s;
  s.period_s = 0.005;
  s.max_age_s = 0.2;
  s.max_channels = 1;
  return s;
}

TEST(VisionLoop, DeliversEstimatesAndFlagsStaleOnes) {
  const BoxScene scene;
  VisionLoop loop(scene.layout, scene.cameras, BoxEstimatorSettings{}, fast_loop());
  EXPECT_TRUE(loop.read(0.0).stale);  // nothing yet
  loop.start();
  loop.write_frames(scene.views(), 10.0);
  const auto t0 = std::chrono::steady_clock::now();
  pivot::vision::VisionReading r;
  while (!(r = loop.read(10.05)).fresh &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(r.fresh);
  EXPECT_TRUE(r.estimate.valid);
  EXPECT_FALSE(r.stale);
  EXPECT_NEAR(r.age_s, 0.05, 1e-12);
  EXPECT_EQ(r.estimate.timestamp_s, 10.0);
  EXPECT_LT(angle_between(pivot::model::rotation_from_quaternion(r.estimate.quaternion_xyzw),
                          scene.T_world_box.linear()),
            0.2 * kDeg);
  // The same estimate, read again: not fresh; stale once older than max_age_s.
  const auto again = loop.read(10.5);
  EXPECT_FALSE(again.fresh);
  EXPECT_TRUE(again.stale);
  EXPECT_EQ(again.estimate.timestamp_s, 10.0);
  // The caller's buffers are copied: overwriting them does not change what the thread sees.
  BoxScene other;
  loop.write_frames(other.views(), 11.0);
  for (auto& im : other.images) std::fill(im.pixels.begin(), im.pixels.end(), 0);
  while (!(r = loop.read(11.0)).fresh &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(r.fresh);
  EXPECT_TRUE(r.estimate.valid);
  EXPECT_EQ(r.estimate.timestamp_s, 11.0);
  loop.stop();
  const auto stats = loop.stats();
  EXPECT_EQ(stats.frames_written, 2u);
  EXPECT_EQ(stats.frames_processed, 2u);
  EXPECT_EQ(stats.valid_estimates, 2u);
  EXPECT_GT(stats.detect_p50_s, 0.0);
  EXPECT_GE(stats.detect_p99_s, stats.detect_p50_s);
  EXPECT_FALSE(stats.running);
}

TEST(VisionLoop, StopReRaisesAParkedError) {
  const BoxScene scene;
  VisionLoopSettings s = fast_loop();
  s.period_s = 1e-4;  // far shorter than one estimate: every processed frame set overruns
  s.max_consecutive_overruns = 2;
  VisionLoop loop(scene.layout, scene.cameras, BoxEstimatorSettings{}, s);
  loop.start();
  const auto t0 = std::chrono::steady_clock::now();
  while (!loop.failed() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
    loop.write_frames(scene.views(), 0.0);  // a new frame set every tick
  }
  ASSERT_TRUE(loop.failed());
  try {
    loop.stop();
    FAIL() << "stop() did not re-raise the watchdog's error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("watchdog"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(loop.stop());  // re-raised once
}

TEST(VisionLoop, RejectsFramesThatDoNotFit) {
  using pivot::test::throw_message;
  const BoxScene scene;
  VisionLoop loop(scene.layout, scene.cameras, BoxEstimatorSettings{}, fast_loop());
  EXPECT_NE(throw_message([&] { loop.write_frames({scene.images[0].view()}, 0.0); })
                .find("one image per camera (2), got 1"),
            std::string::npos);
  std::vector<std::uint8_t> small(100 * 100, 0);
  const ImageView tiny{small.data(), 100, 100, 1, 100};
  EXPECT_NE(throw_message([&] { loop.write_frames({tiny, tiny}, 0.0); }).find("480 x 640"),
            std::string::npos);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(kWidth) * kHeight * 3, 0);
  const ImageView colour{rgb.data(), kWidth, kHeight, 3, kWidth * 3};
  EXPECT_NE(throw_message([&] { loop.write_frames({colour, colour}, 0.0); }).find("max_channels"),
            std::string::npos);
  VisionLoopSettings bad = fast_loop();
  bad.max_age_s = 0.0;
  EXPECT_NE(throw_message([&] {
              VisionLoop l(scene.layout, scene.cameras, BoxEstimatorSettings{}, bad);
            }).find("max_age_s"),
            std::string::npos);
}

}  // namespace
