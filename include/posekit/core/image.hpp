#pragma once
/// \file
/// `ImageView<T>`: a non-owning 2D view (width, height, stride in elements) over user memory,
/// and `Image<T>`: an owning image that hands out views. No I/O: examples load pixels and
/// wrap them.
///
///     std::vector<uint16_t> raw = ...;                          // the user's depth buffer
///     posekit::ImageView<const uint16_t> depth(raw.data(), 640, 480);
///     uint16_t d = depth(x, y);                                 // column x, row y

#include <posekit/core/status.hpp>

#include <algorithm>
#include <cassert>
#include <cstddef>
#include <type_traits>
#include <vector>

namespace posekit {

/// A pixel rectangle [x0, x1] x [y0, y1] (inclusive bounds); empty when x1 < x0 or y1 < y0.
/// Used as a bounding box (render/) and as a region of interest (depth/).
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;

  static PixelBox whole(int width, int height) noexcept { return PixelBox{0, 0, width - 1, height - 1}; }
  bool empty() const noexcept { return x1 < x0 || y1 < y0; }
  bool contains(int x, int y) const noexcept { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
  std::size_t area() const noexcept {
    return empty() ? 0 : static_cast<std::size_t>(x1 - x0 + 1) * static_cast<std::size_t>(y1 - y0 + 1);
  }
  /// Grows the box to include (x, y).
  void add(int x, int y) noexcept {
    if (empty()) {
      x0 = x1 = x;
      y0 = y1 = y;
      return;
    }
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  void add(const PixelBox& b) noexcept {
    if (b.empty()) return;
    add(b.x0, b.y0);
    add(b.x1, b.y1);
  }
  /// Grown by `margin` pixels on every side and clipped to a width x height image.
  PixelBox dilated(int margin, int width, int height) const noexcept {
    if (empty()) return *this;
    return PixelBox{std::max(0, x0 - margin), std::max(0, y0 - margin), std::min(width - 1, x1 + margin),
                    std::min(height - 1, y1 + margin)};
  }
  /// The box at half resolution (pixel x covers x/2), clipped to a width x height image.
  PixelBox halved(int width, int height) const noexcept {
    if (empty()) return *this;
    return PixelBox{x0 / 2, y0 / 2, std::min(width - 1, x1 / 2), std::min(height - 1, y1 / 2)};
  }
};

/// A non-owning view of a row-major image. `stride` is the distance between rows in elements
/// of T (>= width). Pixel (x, y) is column x, row y; x in [0, width), y in [0, height).
/// A view of `T` converts implicitly to a view of `const T`.
template <typename T>
class ImageView {
 public:
  using value_type = T;

  constexpr ImageView() noexcept = default;
  constexpr ImageView(T* data, int width, int height, std::ptrdiff_t stride) noexcept
      : data_(data), width_(width), height_(height), stride_(stride) {}
  constexpr ImageView(T* data, int width, int height) noexcept : ImageView(data, width, height, width) {}

  template <typename U, typename = std::enable_if_t<std::is_same_v<const U, T> && !std::is_same_v<U, T>>>
  constexpr ImageView(const ImageView<U>& other) noexcept  // NOLINT: implicit const-conversion
      : ImageView(other.data(), other.width(), other.height(), other.stride()) {}

  constexpr T* data() const noexcept { return data_; }
  constexpr int width() const noexcept { return width_; }
  constexpr int height() const noexcept { return height_; }
  constexpr std::ptrdiff_t stride() const noexcept { return stride_; }
  constexpr std::size_t size() const noexcept { return static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_); }
  constexpr bool empty() const noexcept { return data_ == nullptr || width_ <= 0 || height_ <= 0; }

  /// True if (x, y) is a pixel of the image.
  constexpr bool contains(int x, int y) const noexcept { return x >= 0 && y >= 0 && x < width_ && y < height_; }

  /// Pixel access; precondition: contains(x, y) (checked by assert in debug builds).
  T& operator()(int x, int y) const noexcept {
    assert(contains(x, y));
    return data_[static_cast<std::ptrdiff_t>(y) * stride_ + x];
  }
  /// Pointer to the first pixel of row y.
  T* row(int y) const noexcept {
    assert(y >= 0 && y < height_);
    return data_ + static_cast<std::ptrdiff_t>(y) * stride_;
  }

  /// A sub-view of the rectangle [x, x + w) x [y, y + h), sharing memory; precondition: inside.
  ImageView sub_view(int x, int y, int w, int h) const noexcept {
    assert(x >= 0 && y >= 0 && w >= 0 && h >= 0 && x + w <= width_ && y + h <= height_);
    return ImageView(data_ + static_cast<std::ptrdiff_t>(y) * stride_ + x, w, h, stride_);
  }

  /// Ok, or why this view cannot be used as an input image: EmptyInput for a null or
  /// zero-size view, InvalidArgument for a stride shorter than a row.
  Status validate() const noexcept {
    if (empty()) return Status(StatusCode::EmptyInput, "image view is empty (null data or zero size)");
    if (stride_ < width_) return Status(StatusCode::InvalidArgument, "image stride is shorter than its width");
    return Status::ok();
  }

 private:
  T* data_ = nullptr;
  int width_ = 0;
  int height_ = 0;
  std::ptrdiff_t stride_ = 0;
};

/// An owning, contiguous (stride == width) row-major image.
template <typename T>
class Image {
 public:
  using value_type = T;

  Image() = default;
  Image(int width, int height, const T& fill = T{})
      : width_(width > 0 ? width : 0),
        height_(height > 0 ? height : 0),
        pixels_(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), fill) {}

  /// Resizes only when the size changes, so a buffer reused frame after frame allocates once.
  void resize(int width, int height) {
    width = width > 0 ? width : 0;
    height = height > 0 ? height : 0;
    if (width == width_ && height == height_) return;
    width_ = width;
    height_ = height;
    pixels_.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
  }
  void fill(const T& value) { std::fill(pixels_.begin(), pixels_.end(), value); }

  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }
  std::size_t size() const noexcept { return pixels_.size(); }
  bool empty() const noexcept { return pixels_.empty(); }
  T* data() noexcept { return pixels_.data(); }
  const T* data() const noexcept { return pixels_.data(); }

  T& operator()(int x, int y) noexcept { return view()(x, y); }
  const T& operator()(int x, int y) const noexcept { return view()(x, y); }

  ImageView<T> view() noexcept { return ImageView<T>(pixels_.data(), width_, height_); }
  ImageView<const T> view() const noexcept { return ImageView<const T>(pixels_.data(), width_, height_); }
  operator ImageView<T>() noexcept { return view(); }              // NOLINT: implicit by design
  operator ImageView<const T>() const noexcept { return view(); }  // NOLINT: implicit by design

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<T> pixels_;
};

}  // namespace posekit
