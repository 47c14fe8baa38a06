// Bytes on the air over a whole mission, DDF vs naive over the same simulated radio (issue:
// communication): 5 robots, 50 to 1600 poses per robot. DDF condenses and announces a fixed number
// of times per mission (--shares, default 10: every poses/10 steps) — its bytes follow the size of
// the condensed graphs, which is set by the landmarks, not the poses; naive floods every raw
// measurement (and relays it). Also the final map error of both against the loss rate. The byte
// counts and errors are deterministic for a seed (no timing): one run per point.
//   bench_bytes [--poses-list 50,100,...] [--shares N] [--radio SPEC] [--loss-list 0,0.1,...]
//               [--loss-poses N] [--out DIR]
// Writes DIR/bytes_vs_poses.csv, DIR/bytes_vs_poses.svg and DIR/error_vs_loss.csv.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/radio.hpp"
#include "ddfsam_sim/scenario.hpp"
#include "ddfsam_sim/team_runner.hpp"

namespace {

using namespace ddfsam::sim;

std::vector<double> parseList(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) values.push_back(std::atof(item.c_str()));
  return values;
}

struct Point {
  int poses = 0;
  double loss = 0;
  std::uint64_t ddf_bytes = 0, naive_bytes = 0;
  double ddf_error = 0, naive_error = 0;  // mean over robots of each robot's final map error
  int ddf_maps = 0, naive_maps = 0;       // robots with a scorable map
};

// Mean over robots of each robot's final map error, and how many robots had a scorable map.
template <typename Robots>
double meanError(const Robots& robots, const Scenario& scenario, int* maps) {
  double sum = 0;
  *maps = 0;
  for (const auto& r : robots) {
    const MapError e = landmarkErrorAligned(r.landmarks, scenario.truth.landmarks);
    if (e.ok) sum += e.mean, ++*maps;
  }
  return *maps > 0 ? sum / *maps : 0;
}

Point runPoint(int poses, double loss, int shares, const RadioParams& radio) {
  TeamScenarioParams params;
  params.poses = poses;
  const Scenario scenario = generateTeamScenario(params);
  TeamRunOptions options;
  options.radio = radio;
  options.radio.loss = loss;
  options.share_every = std::max(1, poses / shares);
  Point p;
  p.poses = poses;
  p.loss = loss;
  const TeamRunResult ddf = runDdfTeam(scenario, options);
  p.ddf_bytes = ddf.bytes_total;
  p.ddf_error = meanError(ddf.robots, scenario, &p.ddf_maps);
  const NaiveTeamResult naive = runNaiveTeam(scenario, options);
  p.naive_bytes = naive.bytes_total;
  p.naive_error = meanError(naive.robots, scenario, &p.naive_maps);
  return p;
}

void writeSvg(const std::string& path, const std::vector<Point>& points) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return;
  const double w = 640, h = 420, l = 80, r = 20, t = 40, b = 60;
  double x_lo = 1e300, x_hi = 0, y_lo = 1e300, y_hi = 0;
  for (const Point& p : points) {
    x_lo = std::min(x_lo, double(p.poses)), x_hi = std::max(x_hi, double(p.poses));
    for (double y : {double(p.ddf_bytes), double(p.naive_bytes)}) y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
  }
  const double lx0 = std::log10(x_lo), lx1 = std::log10(x_hi) + 1e-9;
  const double ly0 = std::floor(std::log10(y_lo)), ly1 = std::ceil(std::log10(y_hi) + 1e-9);
  auto X = [&](double x) { return l + (w - l - r) * (std::log10(x) - lx0) / (lx1 - lx0); };
  auto Y = [&](double y) { return h - b - (h - t - b) * (std::log10(y) - ly0) / (ly1 - ly0); };
  std::fprintf(f, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" font-family=\"sans-serif\">\n", w, h);
  std::fprintf(f, "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n");
  std::fprintf(f, "<text x=\"%.0f\" y=\"24\" font-size=\"15\">Bytes on the air over the mission (5 robots, log-log)</text>\n", l);
  std::fprintf(f, "<rect x=\"%.0f\" y=\"%.0f\" width=\"%.0f\" height=\"%.0f\" fill=\"none\" stroke=\"#999\"/>\n", l, t, w - l - r, h - t - b);
  for (double e = ly0; e <= ly1; ++e) {
    std::fprintf(f, "<path d=\"M%.1f %.1fh%.1f\" stroke=\"#eee\"/><text x=\"%.1f\" y=\"%.1f\" font-size=\"11\" text-anchor=\"end\">1e%.0f</text>\n",
                 l, Y(std::pow(10, e)), w - l - r, l - 6, Y(std::pow(10, e)) + 4, e);
  }
  for (const Point& p : points)
    std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"11\" text-anchor=\"middle\">%d</text>\n", X(p.poses), h - b + 16, p.poses);
  std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"12\" text-anchor=\"middle\">poses per robot</text>\n", (l + w - r) / 2, h - 18);
  std::fprintf(f, "<text x=\"18\" y=\"%.1f\" font-size=\"12\" transform=\"rotate(-90 18 %.1f)\" text-anchor=\"middle\">bytes</text>\n",
               (t + h - b) / 2, (t + h - b) / 2);
  const char* colours[] = {"#1f77b4", "#d62728"};
  const char* names[] = {"DDF-SAM", "naive"};
  for (int s = 0; s < 2; ++s) {
    std::fprintf(f, "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"2\" points=\"", colours[s]);
    for (const Point& p : points) std::fprintf(f, "%.1f,%.1f ", X(p.poses), Y(double(s == 0 ? p.ddf_bytes : p.naive_bytes)));
    std::fprintf(f, "\"/>\n");
    for (const Point& p : points)
      std::fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\"/>\n", X(p.poses), Y(double(s == 0 ? p.ddf_bytes : p.naive_bytes)), colours[s]);
    std::fprintf(f, "<path d=\"M%.1f %.1fh20\" stroke=\"%s\" stroke-width=\"2\"/><text x=\"%.1f\" y=\"%.1f\" font-size=\"12\">%s</text>\n",
                 l + 12, t + 16 + 16.0 * s, colours[s], l + 38, t + 20 + 16.0 * s, names[s]);
  }
  std::fprintf(f, "</svg>\n");
  std::fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<double> poses_list = {50, 100, 200, 400, 800, 1600};
  std::vector<double> loss_list = {0, 0.1, 0.3, 0.5};
  int loss_poses = 200;
  int shares = 10;
  std::string out_dir = "benchmarks/results";
  RadioParams radio;
  for (int i = 1; i < argc; ++i) {
    std::string error;
    if (!std::strcmp(argv[i], "--poses-list") && i + 1 < argc) poses_list = parseList(argv[++i]);
    else if (!std::strcmp(argv[i], "--loss-list") && i + 1 < argc) loss_list = parseList(argv[++i]);
    else if (!std::strcmp(argv[i], "--loss-poses") && i + 1 < argc) loss_poses = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--shares") && i + 1 < argc) shares = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out_dir = argv[++i];
    else if (!std::strcmp(argv[i], "--radio") && i + 1 < argc) {
      if (!parseRadioParams(argv[++i], &radio, &error)) {
        std::fprintf(stderr, "bench_bytes: %s\n", error.c_str());
        return 2;
      }
    } else {
      std::printf("usage: bench_bytes [--poses-list 50,100,...] [--shares N] [--radio SPEC] [--loss-list 0,0.1,...]\n"
                  "                   [--loss-poses N] [--out DIR]\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (shares < 1 || loss_poses < 2 || poses_list.empty()) return 2;
  std::printf("radio: range %g m, %g B/s, mtu %zu, latency %g s; DDF shares %d times per mission\n\n", radio.range_m,
              radio.bandwidth_bytes_per_s, radio.mtu, radio.latency_s, shares);
  std::vector<Point> points;
  std::printf("%8s %14s %14s %10s %12s %12s\n", "poses", "ddf_bytes", "naive_bytes", "ddf/naive", "ddf_err_m", "naive_err_m");
  for (double poses : poses_list) {
    const Point p = runPoint(int(poses), 0, shares, radio);
    points.push_back(p);
    std::printf("%8d %14llu %14llu %10.3f %12.4f %12.4f\n", p.poses, static_cast<unsigned long long>(p.ddf_bytes),
                static_cast<unsigned long long>(p.naive_bytes), double(p.ddf_bytes) / double(p.naive_bytes), p.ddf_error,
                p.naive_error);
    std::fflush(stdout);
  }
  // Where the lines cross (every sign change of log(ddf / naive), interpolated in log-log).
  bool crossed = false, always_cheaper = true;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double b = std::log(double(points[i].ddf_bytes) / double(points[i].naive_bytes));
    always_cheaper = always_cheaper && b <= 0;
    if (i == 0) continue;
    const double a = std::log(double(points[i - 1].ddf_bytes) / double(points[i - 1].naive_bytes));
    if ((a > 0) == (b > 0)) continue;
    const double x = std::exp(std::log(double(points[i - 1].poses)) +
                              (std::log(double(points[i].poses)) - std::log(double(points[i - 1].poses))) * a / (a - b));
    std::printf("\nthe lines cross at about %.0f poses per robot: DDF %s from there on\n", x,
                b <= 0 ? "cheaper" : "dearer");
    crossed = true;
  }
  if (always_cheaper) std::printf("\nDDF is cheaper than naive at every size measured\n");
  else if (!crossed) std::printf("\nDDF is dearer than naive at every size measured\n");
  FILE* csv = std::fopen((out_dir + "/bytes_vs_poses.csv").c_str(), "w");
  if (csv != nullptr) {
    std::fprintf(csv, "poses_per_robot,ddf_bytes,naive_bytes,ddf_error_m,naive_error_m\n");
    for (const Point& p : points)
      std::fprintf(csv, "%d,%llu,%llu,%.6f,%.6f\n", p.poses, static_cast<unsigned long long>(p.ddf_bytes),
                   static_cast<unsigned long long>(p.naive_bytes), p.ddf_error, p.naive_error);
    std::fclose(csv);
  }
  writeSvg(out_dir + "/bytes_vs_poses.svg", points);

  std::printf("\nfinal map error against loss (%d poses per robot)\n%8s %14s %14s %12s %12s\n", loss_poses, "loss",
              "ddf_bytes", "naive_bytes", "ddf_err_m", "naive_err_m");
  csv = std::fopen((out_dir + "/error_vs_loss.csv").c_str(), "w");
  if (csv != nullptr) std::fprintf(csv, "loss,ddf_bytes,naive_bytes,ddf_error_m,naive_error_m,ddf_maps,naive_maps\n");
  for (double loss : loss_list) {
    const Point p = runPoint(loss_poses, loss, shares, radio);
    std::printf("%8.2f %14llu %14llu %12.4f %12.4f\n", loss, static_cast<unsigned long long>(p.ddf_bytes),
                static_cast<unsigned long long>(p.naive_bytes), p.ddf_error, p.naive_error);
    std::fflush(stdout);
    if (csv != nullptr)
      std::fprintf(csv, "%.2f,%llu,%llu,%.6f,%.6f,%d,%d\n", loss, static_cast<unsigned long long>(p.ddf_bytes),
                   static_cast<unsigned long long>(p.naive_bytes), p.ddf_error, p.naive_error, p.ddf_maps, p.naive_maps);
  }
  if (csv != nullptr) std::fclose(csv);
  return 0;
}
