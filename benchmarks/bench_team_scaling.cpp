// Team scaling benchmark: the paper's Figures 5 (time against trajectory length) and 6 (map error
// against trajectory length). For each number of poses per robot (default 50 ... 1600; 5 robots,
// 120 landmarks and the other defaults of TeamScenarioParams, fixed seed) the team scenario is
// generated and solved by the naive joint solve (solveNaive) and by DDF-SAM over direct delivery
// (runDdfDirect). Reported per size, as medians over repeats:
//   naive_ms          solveNaive's total_ms (build + order + optimize of the joint graph)
//   local_ms          mean over robots of build + optimize of its local map (and the max)
//   condense_ms       mean over robots of condense (and the max)
//   neighborhood_ms   mean over robots of build + solve of its neighbourhood map (and the max)
// and, from the first run (the solves are deterministic), the landmark error after alignment to
// the truth: naive's, DDF's (mean over robots of each robot's neighbourhood-map mean error) and
// DDF's worst robot. Writes DIR/fig5_time_vs_poses.{csv,svg} and DIR/fig6_error_vs_poses.{csv,svg}
// and prints both tables.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "ddfsam_sim/ddf_direct.hpp"
#include "ddfsam_sim/metrics.hpp"
#include "ddfsam_sim/naive.hpp"
#include "ddfsam_sim/scenario.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A size whose first naive + DDF run takes longer than this (seconds) is not repeated, so that
// the default run stays within a few minutes; the output says so.
constexpr double kSlowRunSeconds = 20.0;

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

bool parseList(const char* s, std::vector<int>* out) {
  out->clear();
  const std::string text(s);
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 2 || v > 1000000) return false;
    out->push_back(int(v));
    pos = comma + 1;
  }
  return !out->empty();
}

struct Row {
  int poses = 0;
  int repeats = 0;
  double naive_ms = kNaN, naive_min_ms = kNaN;
  double local_ms = kNaN, condense_ms = kNaN, neighborhood_ms = kNaN, neighborhood_min_ms = kNaN;
  double local_max_ms = kNaN, condense_max_ms = kNaN, neighborhood_max_ms = kNaN;
  double naive_error = kNaN, ddf_error = kNaN, ddf_worst_error = kNaN;
  unsigned naive_iterations = 0, neighborhood_iterations_max = 0;
  std::size_t naive_rows = 0;
  bool naive_ok = true, ddf_ok = true;
  double relativeDifference() const { return (ddf_error - naive_error) / naive_error; }
};

// ---- SVG: a hand-written line plot with a log x axis and a log or linear y axis ----

struct Series {
  std::string name;
  const char* color;
  bool dashed;
  std::vector<double> y;  // one per x; NaN (or <= 0 on a log axis) is a gap
  double width = 2;       // a wide, translucent line stays visible under one that coincides with it
  double opacity = 1;
};

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string tickLabel(double v) { return fmt("%g", v); }

bool writePlot(const std::string& path, const std::string& title, const std::string& x_label,
               const std::string& y_label, const std::vector<double>& xs, const std::vector<Series>& series,
               bool log_y, const std::string& note) {
  const double W = 760, H = 500, left = 80, right = 210, top = 50, bottom = 70;
  const double pw = W - left - right, ph = H - top - bottom;
  double xmin = *std::min_element(xs.begin(), xs.end()), xmax = *std::max_element(xs.begin(), xs.end());
  if (xmin == xmax) xmin /= 2, xmax *= 2;
  double ymin = std::numeric_limits<double>::infinity(), ymax = -ymin;
  for (const Series& s : series)
    for (double v : s.y)
      if (std::isfinite(v) && (!log_y || v > 0)) ymin = std::min(ymin, v), ymax = std::max(ymax, v);
  if (!std::isfinite(ymin)) ymin = 1, ymax = 10;
  std::vector<double> yticks;
  if (log_y) {
    ymin = std::pow(10.0, std::floor(std::log10(ymin)));
    ymax = std::pow(10.0, std::ceil(std::log10(ymax)));
    if (ymin == ymax) ymax *= 10;
    for (double d = ymin; d <= ymax * 1.0001; d *= 10) yticks.push_back(d);
  } else {
    ymin = 0;
    const double raw = ymax / 5;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double step = raw / mag < 2 ? 2 * mag : raw / mag < 5 ? 5 * mag : 10 * mag;
    ymax = step * std::ceil(ymax * 1.1 / step);
    for (double t = 0; t <= ymax + step / 2; t += step) yticks.push_back(t);
  }
  auto X = [&](double x) { return left + pw * (std::log(x / xmin) / std::log(xmax / xmin)); };
  auto Y = [&](double y) {
    const double f = log_y ? std::log(y / ymin) / std::log(ymax / ymin) : (y - ymin) / (ymax - ymin);
    return top + ph * (1 - f);
  };
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" viewBox=\"0 0 %.0f %.0f\" "
               "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
               W, H, W, H);
  std::fprintf(f, "<text x=\"%.1f\" y=\"28\" text-anchor=\"middle\" font-size=\"15\">%s</text>\n", left + pw / 2,
               title.c_str());
  // Grid and ticks.
  for (double t : yticks) {
    std::fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>\n", left, Y(t), left + pw, Y(t));
    std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%s</text>\n", left - 6, Y(t) + 4,
                 tickLabel(t).c_str());
  }
  if (log_y)  // minor ticks at 2 and 5 of every decade
    for (double d = ymin; d < ymax; d *= 10)
      for (double m : {2.0, 5.0})
        std::fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#eee\"/>\n", left, Y(d * m),
                     left + pw, Y(d * m));
  for (double x : xs) {
    std::fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>\n", X(x), top, X(x), top + ph);
    std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%g</text>\n", X(x), top + ph + 18, x);
  }
  std::fprintf(f, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"black\"/>\n", left,
               top, pw, ph);
  std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>\n", left + pw / 2, H - 30,
               x_label.c_str());
  std::fprintf(f, "<text transform=\"translate(22 %.1f) rotate(-90)\" text-anchor=\"middle\">%s</text>\n", top + ph / 2,
               y_label.c_str());
  if (!note.empty())
    std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\" font-size=\"10\" fill=\"#555\">%s</text>\n",
                 left + pw / 2, H - 10, note.c_str());
  // Lines and markers.
  for (const Series& s : series) {
    std::string d;
    bool pen = false;
    for (std::size_t i = 0; i < xs.size() && i < s.y.size(); ++i) {
      const double v = s.y[i];
      if (!std::isfinite(v) || (log_y && v <= 0)) {
        pen = false;
        continue;
      }
      d += fmt(pen ? " L%.1f" : " M%.1f", X(xs[i])) + fmt(",%.1f", Y(v));
      pen = true;
    }
    std::fprintf(f, "<path d=\"%s\" fill=\"none\" stroke=\"%s\" stroke-width=\"%.1f\" opacity=\"%.2f\"%s/>\n",
                 d.c_str(), s.color, s.dashed ? 1.2 : s.width, s.opacity, s.dashed ? " stroke-dasharray=\"5 3\"" : "");
    for (std::size_t i = 0; i < xs.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.y[i]) && (!log_y || s.y[i] > 0))
        std::fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"%s\" opacity=\"%.2f\"/>\n", X(xs[i]),
                     Y(s.y[i]), s.dashed ? 2.0 : 1.75 + s.width * 0.9, s.color, s.opacity);
  }
  // Legend.
  double ly = top + 10;
  for (const Series& s : series) {
    const double lx = left + pw + 15;
    std::fprintf(f,
                 "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"%.1f\" "
                 "opacity=\"%.2f\"%s/>\n",
                 lx, ly, lx + 28, ly, s.color, s.dashed ? 1.2 : s.width, s.opacity,
                 s.dashed ? " stroke-dasharray=\"5 3\"" : "");
    std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\">%s</text>\n", lx + 34, ly + 4, s.name.c_str());
    ly += 20;
  }
  std::fprintf(f, "</svg>\n");
  return std::fclose(f) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  using ddfsam::Status;
  std::vector<int> poses_list = {50, 100, 200, 400, 800, 1600};
  int repeats = 3;
  std::string out_dir = "benchmarks/results";
  ddfsam::sim::TeamScenarioParams base;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--poses-list") && i + 1 < argc) {
      if (!parseList(argv[++i], &poses_list)) {
        std::fprintf(stderr, "bench_team_scaling: --poses-list expects a comma-separated list of integers >= 2\n");
        return 2;
      }
    } else if (!std::strcmp(argv[i], "--robots") && i + 1 < argc) base.robots = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--landmarks") && i + 1 < argc) base.landmarks = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) base.seed = std::strtoull(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out_dir = argv[++i];
    else {
      std::printf(
          "usage: bench_team_scaling [--poses-list a,b,c] [--repeats N] [--robots N] [--landmarks N] [--seed S] [--out DIR]\n"
          "  defaults: --poses-list 50,100,200,400,800,1600 --repeats 3 --robots 5 --landmarks 120 --seed 1\n"
          "  --out benchmarks/results (relative to the working directory)\n");
      return std::strcmp(argv[i], "--help") == 0 ? 0 : 2;
    }
  }
  if (repeats < 1 || base.robots < 1 || base.landmarks < 1) return 2;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "bench_team_scaling: cannot create %s: %s\n", out_dir.c_str(), ec.message().c_str());
    return 1;
  }

  std::printf("team scaling: %d robots, %d landmarks, seed %llu, poses per robot:", base.robots, base.landmarks,
              static_cast<unsigned long long>(base.seed));
  for (int p : poses_list) std::printf(" %d", p);
  std::printf("; up to %d repeats per size\n", repeats);
  std::fflush(stdout);

  const auto bench_start = std::chrono::steady_clock::now();
  std::vector<Row> rows;
  bool any_reduced = false;
  for (int poses : poses_list) {
    ddfsam::sim::TeamScenarioParams params = base;
    params.poses = poses;
    const ddfsam::sim::Scenario scenario = ddfsam::sim::generateTeamScenario(params);
    Row row;
    row.poses = poses;
    std::vector<double> naive_ms, local_ms, condense_ms, nbhd_ms, local_max, condense_max, nbhd_max;
    int planned = repeats;
    for (int r = 0; r < planned; ++r) {
      const auto run_start = std::chrono::steady_clock::now();
      const ddfsam::sim::NaiveResult naive = ddfsam::sim::solveNaive(scenario);
      if (naive.status != Status::kOk) {
        if (r == 0)
          std::fprintf(stderr, "[%d poses] naive failed: %s (%s)\n", poses, ddfsam::statusName(naive.status),
                       naive.message.c_str());
        row.naive_ok = false;
      } else {
        naive_ms.push_back(naive.total_ms);
      }
      const ddfsam::sim::DdfResult ddf = ddfsam::sim::runDdfDirect(scenario);
      if (ddf.status != Status::kOk) {
        for (const auto& robot : ddf.robots)
          if (robot.status != Status::kOk && r == 0)
            std::fprintf(stderr, "[%d poses] ddf: %s\n", poses, robot.message.c_str());
        row.ddf_ok = false;
      }
      double sums[3] = {0, 0, 0}, maxs[3] = {0, 0, 0};
      for (const auto& robot : ddf.robots) {
        const double v[3] = {robot.local_ms, robot.condense_ms, robot.neighborhood_ms};
        for (int k = 0; k < 3; ++k) sums[k] += v[k], maxs[k] = std::max(maxs[k], v[k]);
        row.neighborhood_iterations_max = std::max(row.neighborhood_iterations_max, robot.neighborhood_iterations);
      }
      const double n = ddf.robots.empty() ? kNaN : double(ddf.robots.size());
      local_ms.push_back(sums[0] / n), condense_ms.push_back(sums[1] / n), nbhd_ms.push_back(sums[2] / n);
      local_max.push_back(maxs[0]), condense_max.push_back(maxs[1]), nbhd_max.push_back(maxs[2]);
      if (r == 0) {
        // Errors: deterministic, from the first run.
        if (naive.status == Status::kOk) {
          const auto e = ddfsam::sim::landmarkErrorAligned(naive.landmarks, scenario.truth.landmarks);
          if (e.ok) row.naive_error = e.mean;
          row.naive_iterations = naive.summary.iterations;
          row.naive_rows = naive.rows;
        }
        double sum = 0, worst = 0;
        int count = 0;
        for (const auto& robot : ddf.robots) {
          const auto e = ddfsam::sim::landmarkErrorAligned(robot.landmarks, scenario.truth.landmarks);
          if (!e.ok) continue;
          sum += e.mean, worst = std::max(worst, e.mean), ++count;
        }
        if (count > 0) row.ddf_error = sum / count, row.ddf_worst_error = worst;
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
        if (seconds > kSlowRunSeconds && planned > 1) {
          planned = 1;
          any_reduced = true;
          std::printf("  [%d poses] one run took %.1f s (naive %.1f s): not repeated (1 repeat instead of %d)\n", poses,
                      seconds, naive.total_ms / 1000, repeats);
        }
      }
    }
    row.repeats = planned;
    row.naive_ms = median(naive_ms);
    row.naive_min_ms = naive_ms.empty() ? kNaN : *std::min_element(naive_ms.begin(), naive_ms.end());
    row.local_ms = median(local_ms), row.condense_ms = median(condense_ms), row.neighborhood_ms = median(nbhd_ms);
    row.local_max_ms = median(local_max), row.condense_max_ms = median(condense_max);
    row.neighborhood_max_ms = median(nbhd_max);
    row.neighborhood_min_ms = *std::min_element(nbhd_ms.begin(), nbhd_ms.end());
    std::printf("  [%d poses] naive %.1f ms, local %.2f ms, condense %.2f ms, neighbourhood %.2f ms (%d repeats)\n",
                poses, row.naive_ms, row.local_ms, row.condense_ms, row.neighborhood_ms, planned);
    std::fflush(stdout);
    if (row.naive_ms > 10000)
      std::printf("  [%d poses] naive takes %.1f s per solve (> 10 s): kept, it is the point of the figure\n", poses,
                  row.naive_ms / 1000);
    rows.push_back(row);
  }
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count();

  // CSV files.
  const std::string fig5 = out_dir + "/fig5_time_vs_poses", fig6 = out_dir + "/fig6_error_vs_poses";
  FILE* f = std::fopen((fig5 + ".csv").c_str(), "w");
  if (f == nullptr) return 1;
  std::fprintf(f,
               "poses_per_robot,naive_ms,local_ms,condense_ms,neighborhood_ms,local_max_ms,condense_max_ms,"
               "neighborhood_max_ms,repeats,neighborhood_iterations_max,naive_min_ms,neighborhood_min_ms\n");
  for (const Row& r : rows)
    std::fprintf(f, "%d,%.3f,%.3f,%.4f,%.3f,%.3f,%.4f,%.3f,%d,%u,%.3f,%.3f\n", r.poses, r.naive_ms, r.local_ms,
                 r.condense_ms, r.neighborhood_ms, r.local_max_ms, r.condense_max_ms, r.neighborhood_max_ms, r.repeats,
                 r.neighborhood_iterations_max, r.naive_min_ms, r.neighborhood_min_ms);
  if (std::fclose(f) != 0) return 1;
  f = std::fopen((fig6 + ".csv").c_str(), "w");
  if (f == nullptr) return 1;
  std::fprintf(f, "poses_per_robot,naive_error_m,ddf_error_m,ddf_worst_robot_error_m,relative_difference\n");
  for (const Row& r : rows)
    std::fprintf(f, "%d,%.6f,%.6f,%.6f,%.5f\n", r.poses, r.naive_error, r.ddf_error, r.ddf_worst_error,
                 r.relativeDifference());
  if (std::fclose(f) != 0) return 1;

  // SVG plots.
  std::vector<double> xs;
  Series naive{"naive (joint)", "#d62728", false, {}}, local{"local SAM", "#1f77b4", false, {}},
      condense{"condense", "#2ca02c", false, {}}, nbhd{"neighbourhood", "#9467bd", false, {}},
      local_mx{"local SAM, max", "#1f77b4", true, {}}, condense_mx{"condense, max", "#2ca02c", true, {}},
      nbhd_mx{"neighbourhood, max", "#9467bd", true, {}};
  Series e_naive{"naive (joint)", "#d62728", false, {}, 7, 0.45}, e_ddf{"DDF, mean of robots", "#9467bd", false, {}},
      e_worst{"DDF, worst robot", "#333333", true, {}};
  for (const Row& r : rows) {
    xs.push_back(r.poses);
    naive.y.push_back(r.naive_ms), local.y.push_back(r.local_ms), condense.y.push_back(r.condense_ms);
    nbhd.y.push_back(r.neighborhood_ms), local_mx.y.push_back(r.local_max_ms);
    condense_mx.y.push_back(r.condense_max_ms), nbhd_mx.y.push_back(r.neighborhood_max_ms);
    e_naive.y.push_back(r.naive_error), e_ddf.y.push_back(r.ddf_error), e_worst.y.push_back(r.ddf_worst_error);
  }
  const std::string setup = std::to_string(base.robots) + " robots, " + std::to_string(base.landmarks) +
                            " landmarks, seed " + std::to_string(base.seed);
  const bool plots_ok =
      writePlot(fig5 + ".svg", "Fig. 5: computation time vs trajectory length (" + setup + ")", "poses per robot",
                "time per solve (ms, median)", xs, {naive, local, condense, nbhd, local_mx, condense_mx, nbhd_mx}, true,
                "DDF lines: mean over robots of each robot's own time (dashed: slowest robot)") &&
      writePlot(fig6 + ".svg", "Fig. 6: landmark error vs trajectory length (" + setup + ")", "poses per robot",
                "mean landmark error after alignment (m)", xs, {e_naive, e_ddf, e_worst}, false,
                "DDF: each robot's neighbourhood map against the truth (mean over robots; dashed: worst robot)");
  if (!plots_ok) {
    std::fprintf(stderr, "bench_team_scaling: could not write the plots under %s\n", out_dir.c_str());
    return 1;
  }

  // Tables.
  std::printf("\nFig. 5, time (ms, median over repeats; DDF: mean over robots / max over robots)\n");
  std::printf("%8s %11s %9s %9s %9s %9s %9s %9s %4s %6s %11s %9s\n", "poses", "naive", "local", "cond", "nbhd",
              "local_mx", "cond_mx", "nbhd_mx", "reps", "nb_it", "naive_min", "nbhd_min");
  for (const Row& r : rows)
    std::printf("%8d %11.2f %9.2f %9.3f %9.2f %9.2f %9.3f %9.2f %4d %6u %11.2f %9.2f\n", r.poses, r.naive_ms, r.local_ms,
                r.condense_ms, r.neighborhood_ms, r.local_max_ms, r.condense_max_ms, r.neighborhood_max_ms, r.repeats,
                r.neighborhood_iterations_max, r.naive_min_ms, r.neighborhood_min_ms);
  std::printf("\nFig. 6, landmark error after alignment (m); rel_diff = (ddf - naive) / naive\n");
  std::printf("%8s %10s %10s %12s %9s\n", "poses", "naive", "ddf", "ddf_worst", "rel_diff");
  for (const Row& r : rows)
    std::printf("%8d %10.4f %10.4f %12.4f %+8.2f%%\n", r.poses, r.naive_error, r.ddf_error, r.ddf_worst_error,
                100 * r.relativeDifference());

  // The checks.
  bool within = true;
  for (const Row& r : rows)
    if (!(std::fabs(r.relativeDifference()) <= 0.02)) within = false;
  double nmin = std::numeric_limits<double>::infinity(), nmax = 0;
  for (const Row& r : rows)
    if (std::isfinite(r.neighborhood_ms)) nmin = std::min(nmin, r.neighborhood_ms), nmax = std::max(nmax, r.neighborhood_ms);
  std::printf("\nDDF mean error within 2%% of naive at every size: %s\n", within ? "yes" : "NO");
  for (const Row& r : rows)
    if (!(std::fabs(r.relativeDifference()) <= 0.02))
      std::printf("  %d poses: %+.2f%%\n", r.poses, 100 * r.relativeDifference());
  std::printf("neighbourhood_ms from %d to %d poses: %.2f .. %.2f ms (max/min %.2f)\n", rows.front().poses,
              rows.back().poses, nmin, nmax, nmax / nmin);
  bool failures = false;
  for (const Row& r : rows)
    if (!r.naive_ok || !r.ddf_ok) {
      std::printf("FAILURES at %d poses:%s%s\n", r.poses, r.naive_ok ? "" : " naive", r.ddf_ok ? "" : " ddf");
      failures = true;
    }
  if (any_reduced) std::printf("some sizes ran once instead of %d times (see above)\n", repeats);
  std::printf("total %.1f s; wrote %s.{csv,svg} and %s.{csv,svg}\n", total_s, fig5.c_str(), fig6.c_str());
  return failures ? 1 : 0;
}
