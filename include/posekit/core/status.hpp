#pragma once
/// \file
/// `Status` and `Result<T>`: how posekit says what went wrong.
///
/// posekit never returns a garbage pose silently. Every operation that can fail on bad input
/// (empty clouds, NaN/Inf, a point behind the camera, a degenerate geometry, ...) returns a
/// `Status` naming the problem, and leaves its outputs unchanged. Asserts are reserved for
/// programmer errors (e.g. an index out of range in a view).

#include <optional>
#include <utility>

namespace posekit {

/// What went wrong. `Ok` is the only success value.
enum class StatusCode {
  Ok = 0,
  EmptyInput,             ///< No data (zero points, zero-size image, ...).
  NonFinite,              ///< A NaN or Inf in the input or in an intermediate result.
  SizeMismatch,           ///< Two inputs that must have the same size do not.
  InvalidArgument,        ///< A parameter outside its valid range (e.g. fx <= 0).
  TooFewCorrespondences,  ///< Fewer measurements than the problem needs.
  Degenerate,             ///< The geometry does not constrain every degree of freedom.
  NotConverged,           ///< An iteration hit its limit before its convergence test.
  Diverged,               ///< An iteration's cost grew instead of decreasing.
  NumericalFailure,       ///< A decomposition failed or produced non-finite numbers.
  BehindCamera,           ///< A point at or behind the camera's minimum depth.
  OutOfImage,             ///< A projection outside the image bounds.
};

/// A human-readable name for a status code (static storage, never allocates).
constexpr const char* to_string(StatusCode code) noexcept {
  switch (code) {
    case StatusCode::Ok: return "Ok";
    case StatusCode::EmptyInput: return "EmptyInput";
    case StatusCode::NonFinite: return "NonFinite";
    case StatusCode::SizeMismatch: return "SizeMismatch";
    case StatusCode::InvalidArgument: return "InvalidArgument";
    case StatusCode::TooFewCorrespondences: return "TooFewCorrespondences";
    case StatusCode::Degenerate: return "Degenerate";
    case StatusCode::NotConverged: return "NotConverged";
    case StatusCode::Diverged: return "Diverged";
    case StatusCode::NumericalFailure: return "NumericalFailure";
    case StatusCode::BehindCamera: return "BehindCamera";
    case StatusCode::OutOfImage: return "OutOfImage";
  }
  return "Unknown";
}

/// A status code with an optional message. The message must have static storage duration
/// (a string literal): statuses are created in hot loops and never allocate.
class Status {
 public:
  constexpr Status() noexcept = default;
  constexpr Status(StatusCode code, const char* message = nullptr) noexcept  // NOLINT: implicit by design
      : code_(code), message_(message) {}

  static constexpr Status ok() noexcept { return Status{}; }

  constexpr bool is_ok() const noexcept { return code_ == StatusCode::Ok; }
  constexpr explicit operator bool() const noexcept { return is_ok(); }
  constexpr StatusCode code() const noexcept { return code_; }
  /// The message given at construction, or the code's name when none was given.
  constexpr const char* message() const noexcept { return message_ ? message_ : to_string(code_); }

  friend constexpr bool operator==(const Status& a, const Status& b) noexcept { return a.code_ == b.code_; }
  friend constexpr bool operator!=(const Status& a, const Status& b) noexcept { return a.code_ != b.code_; }
  friend constexpr bool operator==(const Status& a, StatusCode b) noexcept { return a.code_ == b; }
  friend constexpr bool operator!=(const Status& a, StatusCode b) noexcept { return a.code_ != b; }

 private:
  StatusCode code_ = StatusCode::Ok;
  const char* message_ = nullptr;
};

/// A value or the Status that says why there is none.
///
///     Result<double> r = robust::mad_scale(values);
///     if (!r) return r.status();
///     double sigma = *r;
template <typename T>
class Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status) : status_(status) {      // NOLINT: implicit by design
    if (status_.is_ok()) status_ = Status(StatusCode::InvalidArgument, "Result built from Ok without a value");
  }
  Result(StatusCode code) : Result(Status(code)) {}  // NOLINT: implicit by design

  bool has_value() const noexcept { return value_.has_value(); }
  explicit operator bool() const noexcept { return has_value(); }
  const Status& status() const noexcept { return status_; }

  /// The value; precondition: has_value().
  const T& value() const& { return *value_; }
  T& value() & { return *value_; }
  const T& operator*() const& { return *value_; }
  T& operator*() & { return *value_; }
  const T* operator->() const { return &*value_; }
  T* operator->() { return &*value_; }
  /// The value, or `fallback` when there is none.
  T value_or(T fallback) const { return value_ ? *value_ : std::move(fallback); }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace posekit
