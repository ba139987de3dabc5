// plot_kernels: draws posekit's robust kernels (0.5 rho(r^2) and the IRLS weight rho'(r^2)
// against r, default 95%-efficiency constants, unit scale) as an SVG, from the library's own
// kernel types. Used for docs/images/kernels.svg:  plot_kernels docs/images/kernels.svg
#include <posekit/robust/kernels.hpp>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace {
struct Curve {
  const char* name;
  const char* colour;
  std::vector<double> rho, weight;
};

template <typename K>
Curve sample(const char* name, const char* colour, const K& k, const std::vector<double>& r) {
  Curve c{name, colour, {}, {}};
  for (double x : r) {
    c.rho.push_back(0.5 * k.rho(x * x));
    c.weight.push_back(k.weight(x * x));
  }
  return c;
}

std::string polyline(const std::vector<double>& r, const std::vector<double>& y, double x0, double y0, double w, double h,
                     double rmax, double ymax, const char* colour) {
  std::string s = "<polyline fill='none' stroke-width='2' stroke='" + std::string(colour) + "' points='";
  for (std::size_t i = 0; i < r.size(); ++i) {
    const double yy = y[i] > ymax ? ymax : y[i];
    s += std::to_string(x0 + r[i] / rmax * w) + "," + std::to_string(y0 + h - yy / ymax * h) + " ";
  }
  return s + "'/>\n";
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: plot_kernels OUT.svg\n");
    return 2;
  }
  std::vector<double> r;
  for (int i = 0; i <= 400; ++i) r.push_back(8.0 * i / 400);
  using namespace posekit::robust;
  const std::vector<Curve> curves = {sample("L2", "#888888", L2<double>{}, r),
                                     sample("Huber 1.345", "#1f77b4", Huber<double>{}, r),
                                     sample("Tukey 4.6851", "#d62728", Tukey<double>{}, r),
                                     sample("Cauchy 2.3849", "#2ca02c", Cauchy<double>{}, r),
                                     sample("Geman-McClure 3.7874", "#9467bd", GemanMcClure<double>{}, r),
                                     sample("Welsch 2.9846", "#ff7f0e", Welsch<double>{}, r),
                                     sample("Truncated 2.7954", "#8c564b", Truncated<double>{}, r)};
  std::ofstream out(argv[1]);
  if (!out) {
    std::fprintf(stderr, "plot_kernels: cannot write %s\n", argv[1]);
    return 1;
  }
  const double W = 900, H = 380, pw = 380, ph = 280, top = 40;
  out << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
      << "' font-family='sans-serif' font-size='13'>\n<rect width='100%' height='100%' fill='white'/>\n";
  const double lefts[2] = {50, 490};
  const char* titles[2] = {"cost 0.5 rho(r^2)  (clipped at 8)", "IRLS weight rho'(r^2)"};
  for (int p = 0; p < 2; ++p) {
    const double x0 = lefts[p];
    out << "<rect x='" << x0 << "' y='" << top << "' width='" << pw << "' height='" << ph
        << "' fill='none' stroke='black'/>\n<text x='" << x0 << "' y='" << top - 10 << "'>" << titles[p] << "</text>\n";
    for (int t = 0; t <= 8; t += 2)
      out << "<text x='" << x0 + t / 8.0 * pw - 4 << "' y='" << top + ph + 16 << "'>" << t << "</text>\n";
    out << "<text x='" << x0 + pw / 2 - 40 << "' y='" << top + ph + 34 << "'>r / sigma</text>\n";
    for (const Curve& c : curves)
      out << polyline(r, p == 0 ? c.rho : c.weight, x0, top, pw, ph, 8.0, p == 0 ? 8.0 : 1.05, c.colour);
  }
  for (std::size_t i = 0; i < curves.size(); ++i)
    out << "<text x='" << 500 + 0 << "' y='" << top + 20 + 16 * i << "' dx='230' fill='" << curves[i].colour << "'>"
        << curves[i].name << "</text>\n";
  out << "</svg>\n";
  std::printf("wrote %s\n", argv[1]);
  return 0;
}
