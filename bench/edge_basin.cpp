// edge_basin: the edge tracker's convergence basin on the synthetic bracket (docs/edge.md,
// "Measured"). The scene is the tracker tests' cluttered frame (tests/edge_scene.hpp: the
// bracket at 45 cm, two distractor lines, an occluding bar, noise); each start is the true
// pose moved by a rotation of the given angle about a random axis and a translation of the
// given length, and counts as converged when, after three track() calls on the frame, it is
// under 0.5 deg / 2 mm and Tracking.
//
//   edge_basin --starts 40 --seed 12 --degrees 3 5 2 5 10 5 10 --metres 0.005 0.005 0.01 0.01 0.01 0.02 0.02
//              --shift-search 0 8                                                  (one line)
//
// Prints a Markdown table, a row per (degrees, metres) pair and a column per shift-search
// radius (0: off; 8: the default). --float runs the tracker in float.
#include "../examples/io/cli.hpp"
#include "edge_scene.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

namespace {

template <typename S>
int run(int starts, unsigned seed, const std::vector<double>& degrees, const std::vector<double>& metres,
        const std::vector<int>& radii) {
  using namespace posekit;
  posekit_test::EdgeScene<S> scene = posekit_test::cluttered_scene<S>();
  if (const Status s = scene.render(); !s) {
    std::fprintf(stderr, "edge_basin: the synthetic frame could not be drawn: %s\n", s.message());
    return 1;
  }
  std::printf("| start |");
  for (int r : radii) std::printf(" shift search %d |", r);
  std::printf("\n|---|");
  for (std::size_t k = 0; k < radii.size(); ++k) std::printf("---|");
  std::printf("\n");
  for (std::size_t i = 0; i < degrees.size(); ++i) {
    std::printf("| %g deg / %g mm |", degrees[i], metres[i] * 1000.0);
    for (int r : radii) {
      edge::EdgeTrackerOptions<S> options;
      options.motion.enabled = false;  // the same frame again is no motion
      options.shift_search_radius = r;
      int converged = 0;
      for (const posekit_test::StartOutcome& o : posekit_test::track_starts<edge::EdgeTracker<camera::Pinhole<S>>>(
               scene, options, degrees[i], metres[i], starts, seed)) {
        if (!o.status) {
          std::fprintf(stderr, "edge_basin: a start could not be tracked: %s\n", o.status.message());
          return 1;
        }
        converged += o.converged() ? 1 : 0;
      }
      std::printf(" %d/%d |", converged, starts);
      std::fflush(stdout);
    }
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"edge_basin: convergence basin of the edge tracker on the synthetic bracket (docs/edge.md)"};
  int starts = 40;
  unsigned seed = 12;
  std::vector<double> degrees{3, 5, 2, 5, 10, 5, 10};
  std::vector<double> metres{0.005, 0.005, 0.01, 0.01, 0.01, 0.02, 0.02};
  std::vector<int> radii{0, 8};
  bool use_float = false;
  app.add_option("--starts", starts, "random starts per row")->check(posekit_examples::positive());
  app.add_option("--seed", seed, "random seed of the starts");
  app.add_option("--degrees", degrees, "rotation of each row's starts, degrees");
  app.add_option("--metres", metres, "translation of each row's starts, metres (as many as --degrees)");
  app.add_option("--shift-search", radii, "shift-search radii, one column each (0: off)")->check(CLI::Range(0, 64));
  app.add_flag("--float", use_float, "run the tracker in float (default double)");
  if (const int code = posekit_examples::parse(app, argc, argv); code >= 0) return code;
  if (degrees.size() != metres.size()) {
    std::fprintf(stderr, "edge_basin: --degrees has %zu values and --metres %zu; give one translation per rotation\n",
                 degrees.size(), metres.size());
    return 2;
  }
  return use_float ? run<float>(starts, seed, degrees, metres, radii) : run<double>(starts, seed, degrees, metres, radii);
}
