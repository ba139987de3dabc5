// Compiled by ctest with one of the macros below: each must FAIL to compile, with the
// contract's sentence in the error (the test checks the text), not a template novel.
#include <posekit/posekit.hpp>

struct NotAProblem {  // no linearize()
  using Scalar = double;
};
struct NotAKernel {  // weight() missing
  using Scalar = double;
  double rho(double s) const { return s; }
  double d2rho(double) const { return 0; }
};
template <typename Scalar_>
struct NotADistortion {  // undistort() missing
  using Scalar = Scalar_;
  posekit::Status validate() const { return posekit::Status::ok(); }
  posekit::Vector2<Scalar> distort(const posekit::Vector2<Scalar>& m, posekit::Matrix2<Scalar>*) const { return m; }
};

struct NotAModality {  // gate() missing
  using Scalar = float;
  template <typename Frame>
  posekit::Status prepare(const Frame&, const posekit::Isometry3<float>&, int) {
    return posekit::Status::ok();
  }
  bool active() const { return false; }
  posekit::Result<float> update_scale(const posekit::Isometry3<float>&) { return 1.f; }
  template <typename Accumulator>
  posekit::Status linearize(const posekit::Isometry3<float>&, Accumulator&) const {
    return posekit::Status::ok();
  }
  posekit::track::Evidence<float> evidence(const posekit::Isometry3<float>&) const { return {}; }
  float weight() const { return 1; }
};

int main() {
#if defined(POSEKIT_BROKEN_PROBLEM)
  NotAProblem problem;
  posekit::Isometry3<double> T = posekit::Isometry3<double>::Identity();
  posekit::solve::LevenbergMarquardt<double>{}.solve(problem, T);
#elif defined(POSEKIT_BROKEN_KERNEL)
  posekit::solve::NormalEquations<double, 6> ne;
  ne.add_robust(NotAKernel{}, posekit::RowVector6<double>::Ones(), Eigen::Matrix<double, 1, 1>(1.0));
#elif defined(POSEKIT_BROKEN_EDGE_KERNEL)
  using Camera = posekit::camera::Pinhole<double>;
  posekit::edge::EdgeTracker<Camera, NotAKernel> tracker(Camera(500, 500, 320, 240, 640, 480));
  (void)tracker;
#elif defined(POSEKIT_BROKEN_DISTORTION)
  posekit::camera::Camera<posekit::camera::Pinhole<double>, NotADistortion<double> > camera;
  (void)camera;
#elif defined(POSEKIT_BROKEN_MODALITY)
  posekit::track::Tracker<posekit::track::ConstantVelocity<float>, NotAModality> tracker(std::make_tuple(NotAModality{}));
  decltype(tracker)::Report report;
  tracker.track(posekit::track::RgbdFrame<float>{}, report);
#elif defined(POSEKIT_BROKEN_FRAME_LOOP)
  posekit::track::FrameLoop<posekit::track::ConstantVelocity<double> > loop;
  posekit::track::Verdict verdict;
  (void)loop.run(
      nullptr, verdict, [](const posekit::Isometry3<double>&, posekit::track::Correction<double>&) {},  // returns no Status
      [](const posekit::track::Correction<double>&, const posekit::Isometry3<double>&) { return posekit::track::Verdict{}; },
      [](posekit::TrackingState, const posekit::Isometry3<double>&) {});
#endif
  return 0;
}
