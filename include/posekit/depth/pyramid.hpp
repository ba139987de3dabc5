#pragma once
/// \file
/// `LivePyramid<Camera>`: the live side of KinectFusion's front end as one reusable part —
/// per level a depth image (level 0 bilateral-filtered, coarser levels by depth-aware 2x
/// downsampling), a vertex map through the level's camera (distortion included) and a normal
/// map, optionally only within a region of interest. DepthTracker (frame-to-model) and
/// FrameToFrameTracker (model-free) both build on it.
///
///     depth::LivePyramid<Camera> live;
///     live.configure(camera, {});                 // ray tables, once
///     live.compute(depth_metres, &roi);           // per frame (roi: nullptr = whole image)
///     icp::CloudView<float> target = live.cloud(level);   // organised, for projective ICP
///
/// Pixels outside the region are NaN: the last frame's region is cleared first, so the cost
/// follows the region's area. Owns its images; allocates only when the first frame sizes them.

#include <posekit/depth/maps.hpp>
#include <posekit/icp/cloud.hpp>

#include <array>
#include <limits>

namespace posekit {
namespace depth {

template <typename Scalar>
struct PyramidOptions {
  static constexpr int kMaxLevels = 4;
  int levels = 3;      ///< 1..kMaxLevels, half resolution per level
  bool filter = true;  ///< bilateral-filter level 0
  BilateralOptions<Scalar> bilateral;
  NormalOptions<Scalar> normals;
  Scalar downsample_max_difference = Scalar(0.03);  ///< metres (KinectFusion: 3 sigma_depth)
};

template <typename Camera_>
class LivePyramid {
 public:
  using Camera = Camera_;
  using Scalar = typename Camera::Scalar;
  using Options = PyramidOptions<Scalar>;
  static constexpr int kMaxLevels = Options::kMaxLevels;

  /// Level cameras and ray tables. InvalidArgument for bad options or an image too small for
  /// the levels (a level under 8x8 pixels); the camera's own Status otherwise.
  Status configure(const Camera& camera, const Options& options) {
    configured_ = false;
    if (options.levels < 1 || options.levels > kMaxLevels)
      return Status(StatusCode::InvalidArgument, "LivePyramid: levels must be in [1, 4]");
    if (options.filter)
      if (Status s = validate(options.bilateral); !s) return s;
    if (!(options.downsample_max_difference > 0) || !(options.normals.max_relative_jump > 0))
      return Status(StatusCode::InvalidArgument, "LivePyramid: downsample_max_difference and max_relative_jump must be > 0");
    if (Status s = camera.validate(); !s) return s;
    options_ = options;
    for (int l = 0; l < options.levels; ++l) {
      Level& L = levels_[static_cast<std::size_t>(l)];
      L.camera = pyramid_camera(camera, l);
      if (L.camera.width() < 8 || L.camera.height() < 8)
        return Status(StatusCode::InvalidArgument, "LivePyramid: the image is too small for this many pyramid levels");
      if (Status s = L.rays.build(L.camera); !s) return s;
      L.roi = PixelBox{};
    }
    configured_ = true;
    return Status::ok();
  }

  /// Fills every level from `depth` (metres; 0/NaN invalid), within `region` (level-0 pixels;
  /// nullptr: the whole image). SizeMismatch when depth is not the camera's size.
  Status compute(const ImageView<const Scalar>& depth, const PixelBox* region = nullptr) {
    if (!configured_) return Status(StatusCode::InvalidArgument, "LivePyramid: not configured");
    if (Status s = depth.validate(); !s) return s;
    const int W = levels_[0].camera.width(), H = levels_[0].camera.height();
    if (depth.width() != W || depth.height() != H)
      return Status(StatusCode::SizeMismatch, "LivePyramid: the depth image is not the camera's size");
    PixelBox roi = region ? region->dilated(0, W, H) : PixelBox::whole(W, H);
    const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
    for (int l = 0; l < options_.levels; ++l) {
      Level& L = levels_[static_cast<std::size_t>(l)];
      const int w = L.camera.width(), h = L.camera.height();
      if (l > 0) roi = roi.halved(w, h).dilated(1, w, h);
      clear(L.depth, L.roi, nan);
      clear(L.vertices, L.roi, detail::nan3<Scalar>());
      clear(L.normals, L.roi, detail::nan3<Scalar>());
      detail::prepare_output(L.depth, w, h, nan);
      detail::prepare_output(L.vertices, w, h, detail::nan3<Scalar>());
      detail::prepare_output(L.normals, w, h, detail::nan3<Scalar>());
      L.roi = roi;
      if (roi.empty()) continue;
      if (l == 0) {
        if (options_.filter) {
          if (Status s = bilateral_filter(depth, L.depth, options_.bilateral, &roi); !s) return s;
        } else {
          for (int y = roi.y0; y <= roi.y1; ++y)
            for (int x = roi.x0; x <= roi.x1; ++x) L.depth(x, y) = valid_depth(depth(x, y)) ? depth(x, y) : nan;
        }
      } else if (Status s = downsample_depth<Scalar>(levels_[static_cast<std::size_t>(l - 1)].depth.view(), L.depth,
                                                     options_.downsample_max_difference, &roi);
                 !s) {
        return s;
      }
      if (Status s = vertex_map<Scalar>(L.depth.view(), L.rays, L.vertices, &roi); !s) return s;
      if (Status s = normal_map<Scalar>(L.vertices.view(), L.normals, options_.normals, &roi); !s) return s;
    }
    return Status::ok();
  }

  int levels() const noexcept { return options_.levels; }
  const Options& options() const noexcept { return options_; }
  const Camera& camera(int l) const { return level(l).camera; }
  const Image<Scalar>& depth(int l) const { return level(l).depth; }
  const Image<Vector3<Scalar>>& vertices(int l) const { return level(l).vertices; }
  const Image<Vector3<Scalar>>& normals(int l) const { return level(l).normals; }
  const PixelBox& region(int l) const { return level(l).roi; }

  /// Level l's vertices and normals as an organised ICP cloud (valid until the next compute).
  icp::CloudView<Scalar> cloud(int l) const {
    const Level& L = level(l);
    icp::CloudView<Scalar> c;
    if (L.vertices.empty()) return c;
    c.points = geometry::PointCloudView<Scalar>(L.vertices.data()->data(), L.vertices.size(), 3);
    c.normals = geometry::PointCloudView<Scalar>(L.normals.data()->data(), L.normals.size(), 3);
    c.width = L.vertices.width();
    c.height = L.vertices.height();
    return c;
  }

 private:
  struct Level {
    Camera camera;
    RayTable<Scalar> rays;
    Image<Scalar> depth;
    Image<Vector3<Scalar>> vertices;
    Image<Vector3<Scalar>> normals;
    PixelBox roi;  ///< where the maps were last computed (NaN elsewhere)
  };

  const Level& level(int l) const { return levels_[static_cast<std::size_t>(l)]; }

  template <typename T>
  static void clear(Image<T>& image, const PixelBox& box, const T& value) {
    if (box.empty() || image.empty()) return;
    for (int y = box.y0; y <= box.y1; ++y) std::fill_n(image.view().row(y) + box.x0, box.x1 - box.x0 + 1, value);
  }

  Options options_;
  bool configured_ = false;
  std::array<Level, kMaxLevels> levels_{};
};

}  // namespace depth
}  // namespace posekit
