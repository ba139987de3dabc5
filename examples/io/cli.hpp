#pragma once
// Command-line helpers shared by the examples (CLI11): bounds whose message is one short line
// naming the flag and the accepted range, and parsing that exits with status 2 on a usage
// error (1 stays the status of a file or data error, 0 of success and --help).

#include <CLI/CLI.hpp>

#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace posekit_examples {

/// A check that the value is a finite number above `lo` (or at least `lo` when `inclusive`).
inline CLI::Validator bounded_below(double lo, bool inclusive) {
  const std::string bound = std::string(inclusive ? ">= " : "> ") + CLI::detail::to_string(lo);
  return CLI::Validator(
      [lo, inclusive, bound](std::string& text) -> std::string {
        double v = 0;
        try {
          std::size_t used = 0;
          v = std::stod(text, &used);
          if (used != text.size()) throw std::invalid_argument(text);
        } catch (const std::exception&) {
          return "expected a number " + bound + ", not '" + text + "'";
        }
        if (!std::isfinite(v) || (inclusive ? !(v >= lo) : !(v > lo))) return "expected a number " + bound + ", not " + text;
        return std::string();
      },
      bound);
}
/// > 0 and >= 0, in place of CLI::PositiveNumber / NonNegativeNumber (whose message spells
/// out DBL_MAX in 300 digits).
inline CLI::Validator positive() { return bounded_below(0, false); }
inline CLI::Validator non_negative() { return bounded_below(0, true); }

/// The exit statuses every tool documents in its --help.
inline constexpr const char* kExitStatus =
    "Exit status: 0 on success, 1 for a file or data error (the message names the file), 2 for a usage error.";

/// Parses the command line: -1 to go on, else the status to exit with (0 after --help, 2 for a
/// usage error, whose message CLI11 has printed). `--help` ends with `exit_status`.
inline int parse(CLI::App& app, int argc, char** argv, const std::string& exit_status = kExitStatus) {
  app.footer(exit_status);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return -1;
}

/// The tracker skeleton's round tolerances on the command line: --round-tolerance-deg and
/// --round-tolerance-mm (degrees; millimetres for a model in metres). A flag not given leaves
/// track::TrackerOptions' default.
struct RoundTolerances {
  double deg = -1, mm = -1;  ///< < 0: not given

  void add_to(CLI::App& app) {
    app.add_option("--round-tolerance-deg", deg,
                   "a further round only when the last corrected the rotation by more than this (degrees; default 0.25)")
        ->check(CLI::Range(0.0, 90.0));
    app.add_option("--round-tolerance-mm", mm,
                   "... or the model's centre by more than this (millimetres, models in metres; default 1)")
        ->check(CLI::Range(0.0, 1000.0));
  }
  template <typename TrackerOptions>
  void apply(TrackerOptions& o) const {
    using Scalar = decltype(o.round_rotation_tolerance);
    if (deg >= 0) o.round_rotation_tolerance = Scalar(deg * 3.14159265358979323846 / 180);
    if (mm >= 0) o.round_translation_tolerance = Scalar(mm / 1000);
  }
};

/// Frame ranges "A-B" or "A", comma-separated (inclusive, frame indices), as for --blank-frames.
struct FrameRanges {
  std::vector<std::pair<int, int>> ranges;
  bool contains(int k) const {
    for (const auto& r : ranges)
      if (k >= r.first && k <= r.second) return true;
    return false;
  }
};

inline bool parse_frame_ranges(const std::string& text, FrameRanges& out) {
  out.ranges.clear();
  std::stringstream list(text);
  std::string item;
  while (std::getline(list, item, ',')) {
    int a = -1, b = -1;
    char dash = 0, extra = 0;
    std::istringstream in(item);
    if (!(in >> a) || a < 0) return false;
    if (in >> dash) {
      if (dash != '-' || !(in >> b) || b < a || (in >> extra)) return false;
    } else {
      b = a;
    }
    out.ranges.emplace_back(a, b);
  }
  return !out.ranges.empty();
}

}  // namespace posekit_examples
