#pragma once
// ORB keypoints and descriptors (Rublee et al. 2011, docs/references.md) from Debian's OpenCV
// (libopencv-features2d-dev), as pose::KeyframeDetector's features: pixels and 32-byte binary
// descriptors. Built only when CMake finds OpenCV's features2d (POSEKIT_HAVE_ORB=1); without
// it OrbFeatures::available() is false and the tools that need it say so. The only OpenCV in
// posekit outside the benchmarks: the headers under include/ never see it.

#include <posekit/core/image.hpp>
#include <posekit/pose/keyframes.hpp>

#include <cstdint>
#include <cstring>
#include <vector>

#ifndef POSEKIT_HAVE_ORB
#define POSEKIT_HAVE_ORB 0  // set by the posekit_features target (examples/CMakeLists.txt)
#endif
#if POSEKIT_HAVE_ORB
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#endif

namespace posekit_examples {

using OrbDescriptor = posekit::pose::BinaryDescriptor<32>;

class OrbFeatures {
 public:
  /// At most `max_features` keypoints per image over 8 pyramid levels (scale 1.2), OpenCV's
  /// default FAST threshold (20).
  explicit OrbFeatures(int max_features = 1000) {
#if POSEKIT_HAVE_ORB
    orb_ = cv::ORB::create(max_features);
#else
    (void)max_features;
#endif
  }

  static constexpr bool available() { return POSEKIT_HAVE_ORB != 0; }

  /// The keypoints of a grey image (pixel centres at integer coordinates, as posekit's) and
  /// their descriptors; false when this build has no ORB.
  bool detect(const posekit::Image<std::uint8_t>& grey, std::vector<posekit::Vector2<float>>& pixels,
              std::vector<OrbDescriptor>& descriptors) {
    pixels.clear();
    descriptors.clear();
#if POSEKIT_HAVE_ORB
    const cv::Mat image(grey.height(), grey.width(), CV_8UC1, const_cast<std::uint8_t*>(grey.view().row(0)),
                        static_cast<std::size_t>(grey.view().stride()) * sizeof(std::uint8_t));
    keypoints_.clear();
    orb_->detectAndCompute(image, cv::noArray(), keypoints_, descriptors_);
    if (descriptors_.rows != static_cast<int>(keypoints_.size()) || (descriptors_.rows > 0 && descriptors_.cols != 32))
      return true;
    for (int i = 0; i < descriptors_.rows; ++i) {
      pixels.emplace_back(keypoints_[std::size_t(i)].pt.x, keypoints_[std::size_t(i)].pt.y);
      OrbDescriptor d;
      std::memcpy(d.bits.data(), descriptors_.ptr<std::uint8_t>(i), 32);
      descriptors.push_back(d);
    }
    return true;
#else
    (void)grey;
    return false;
#endif
  }

 private:
#if POSEKIT_HAVE_ORB
  cv::Ptr<cv::ORB> orb_;
  std::vector<cv::KeyPoint> keypoints_;
  cv::Mat descriptors_;
#endif
};

}  // namespace posekit_examples
