#include "report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace ddfsam::sim::cli {

namespace {

// JSON numbers: NaN and infinity have no JSON spelling, so they become null.
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out += c;
  }
  return out + "\"";
}

const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

// "robots": one object per robot of a ddf run (the keys the README's schema lists).
void writeDdfRobots(FILE* f, const MethodOutcome& o) {
  std::fprintf(f, ",\n    \"robots\": [");
  for (std::size_t r = 0; r < o.ddf_robots.size(); ++r) {
    const DdfRobotOutcome& robot = o.ddf_robots[r];
    const MapError& error = o.ddf_robot_errors[r];
    std::fprintf(f,
                 "%s\n      {\"id\": %d, \"status\": %s, \"local_ms\": %s, \"condense_ms\": %s, \"encode_ms\": %s, "
                 "\"decode_ms\": %s, \"neighborhood_ms\": %s, \"blob_bytes\": %zu, \"landmarks\": %zu, "
                 "\"landmark_error_aligned\": %s, \"local_iterations\": %u, \"neighborhood_iterations\": %u, "
                 "\"max_constraint_violation\": %s, \"graphs_fused\": %u, \"graphs_unanchored\": %u",
                 r == 0 ? "" : ",", robot.id, quoted(statusName(robot.status)).c_str(), num(robot.local_ms).c_str(),
                 num(robot.condense_ms).c_str(), num(robot.encode_ms).c_str(), num(robot.decode_ms).c_str(),
                 num(robot.neighborhood_ms).c_str(), robot.blob_bytes, robot.landmarks.size(),
                 error.ok ? num(error.mean).c_str() : "null", robot.local_iterations, robot.neighborhood_iterations,
                 num(robot.max_constraint_violation).c_str(), robot.graphs_fused, robot.graphs_unanchored);
    std::fprintf(f, ", \"message\": %s, \"exceeded_capacity\": %s", quoted(robot.message).c_str(),
                 robot.exceeded_capacity.empty() ? "null" : quoted(robot.exceeded_capacity).c_str());
    if (o.radio)
      std::fprintf(f,
                   ", \"bytes_sent\": %llu, \"bytes_received\": %llu, \"messages_dropped\": %u, \"messages_lost\": %llu, "
                   "\"slots_held\": %u, \"shares\": %u, \"refreshes\": %u, \"killed_at_step\": %d, \"rejoined_at_step\": %d",
                   static_cast<unsigned long long>(robot.bytes_sent), static_cast<unsigned long long>(robot.bytes_received),
                   robot.messages_dropped, static_cast<unsigned long long>(robot.messages_lost), robot.slots_held,
                   robot.shares, robot.refreshes, robot.killed_at_step, robot.rejoined_at_step);
    if (o.radio)
      std::fprintf(f, ", \"buffer_bytes\": %zu, \"scratch_high_water\": %zu", robot.buffer_bytes, robot.scratch_high_water);
    std::fprintf(f, "}");
  }
  std::fprintf(f, "\n    ]");
}

// "robots" of a naive run over the radio.
void writeNaiveRobots(FILE* f, const MethodOutcome& o) {
  std::fprintf(f, ",\n    \"robots\": [");
  for (std::size_t r = 0; r < o.naive_robots.size(); ++r) {
    const NaiveRobotOutcome& robot = o.naive_robots[r];
    const MapError& error = o.naive_robot_errors[r];
    std::fprintf(f,
                 "%s\n      {\"id\": %d, \"status\": %s, \"bytes_sent\": %llu, \"bytes_received\": %llu, "
                 "\"messages_dropped\": %llu, \"messages_lost\": %llu, \"records_held\": %zu, \"records_total\": %zu, "
                 "\"solve_ms\": %s, \"landmarks\": %zu, \"landmark_error_aligned\": %s, \"killed_at_step\": %d, "
                 "\"rejoined_at_step\": %d}",
                 r == 0 ? "" : ",", robot.id, quoted(statusName(robot.status)).c_str(),
                 static_cast<unsigned long long>(robot.bytes_sent), static_cast<unsigned long long>(robot.bytes_received),
                 static_cast<unsigned long long>(robot.messages_dropped), static_cast<unsigned long long>(robot.messages_lost),
                 robot.records_held, robot.records_total, num(robot.solve_ms).c_str(), robot.landmarks.size(),
                 error.ok ? num(error.mean).c_str() : "null", robot.killed_at_step, robot.rejoined_at_step);
  }
  std::fprintf(f, "\n    ]");
}

// Links over time: one row per robot pair, a bar wherever the pair was linked (the runner records
// the links once per step, so consecutive records merge into one interval).
void writeLinkStrip(FILE* f, const MethodOutcome& o, const Scenario& scenario, double ox, double oy, double width) {
  const std::size_t n = scenario.robots.size();
  const double t_end = std::max(o.mission_seconds, 1e-9);
  double step = t_end;  // the smallest gap between two distinct record times
  for (std::size_t i = 1; i < o.links.size(); ++i)
    if (o.links[i].time > o.links[i - 1].time) step = std::min(step, o.links[i].time - o.links[i - 1].time);
  const double label_w = 60, plot_w = width - label_w;
  auto X = [&](double t) { return ox + label_w + plot_w * t / t_end; };
  std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"14\">links over time (0 - %.0f s; bars: in radio range)</text>\n",
               ox, oy + 16, t_end);
  std::size_t row = 0;
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b, ++row) {
      const double y = oy + 30 + 14.0 * double(row);
      std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"11\">%d-%d</text>\n", ox, y + 10, scenario.robots[a].id,
                   scenario.robots[b].id);
      double start = -1, last = -1;
      auto flush = [&]() {
        if (start >= 0)
          std::fprintf(f, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"10\" fill=\"#4a7\"/>\n", X(start), y,
                       std::max(1.0, X(last + step) - X(start)));
      };
      for (const LinkRecord& l : o.links) {
        if (l.a != int(a) || l.b != int(b)) continue;
        if (start >= 0 && l.time - last > 1.5 * step) {
          flush();
          start = -1;
        }
        if (start < 0) start = l.time;
        last = l.time;
      }
      flush();
    }
}

}  // namespace

bool writeMetricsJson(const std::string& path, const std::string& scenario_dir, const Scenario& scenario,
                      const std::vector<MethodOutcome>& outcomes) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::size_t poses = 0, measurements = 0;
  for (const RobotData& r : scenario.robots) {
    poses += r.initial.size();
    measurements += r.measurements.size();
  }
  std::fprintf(f, "{\n  \"scenario\": %s,\n  \"robots\": %zu,\n  \"poses\": %zu,\n  \"measurements\": %zu",
               quoted(scenario_dir).c_str(), scenario.robots.size(), poses, measurements);
  for (const MethodOutcome& o : outcomes) {
    std::fprintf(f,
                 ",\n  %s: {\n    \"status\": %s,\n    \"total_ms\": %s,\n    \"iterations\": %u,\n"
                 "    \"final_cost\": %s,\n    \"landmark_error_aligned\": %s,\n    \"landmark_rms_aligned\": %s,\n"
                 "    \"landmark_max_aligned\": %s,\n    \"landmarks\": %zu",
                 quoted(o.name).c_str(), quoted(statusName(o.status)).c_str(), num(o.total_ms).c_str(), o.iterations,
                 num(o.final_cost).c_str(), o.error_aligned.ok ? num(o.error_aligned.mean).c_str() : "null",
                 o.error_aligned.ok ? num(o.error_aligned.rms).c_str() : "null",
                 o.error_aligned.ok ? num(o.error_aligned.max).c_str() : "null", o.landmarks.size());
    if (o.radio) std::fprintf(f, ",\n    \"bytes_total\": %llu", static_cast<unsigned long long>(o.bytes_total));
    if (!o.ddf_robots.empty()) writeDdfRobots(f, o);
    if (!o.naive_robots.empty()) writeNaiveRobots(f, o);
    std::fprintf(f, "\n  }");
  }
  std::fprintf(f, "\n}\n");
  return std::fclose(f) == 0;
}

bool writeMapFile(const std::string& path, const std::vector<LandmarkTruth>& landmarks) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  for (const LandmarkTruth& l : landmarks) std::fprintf(f, "LANDMARK %d %.17g %.17g\n", l.id, l.x, l.y);
  return std::fclose(f) == 0;
}

bool writeReportSvg(const std::string& path, const Scenario& scenario, const std::vector<MethodOutcome>& outcomes) {
  // World bounds over everything drawn.
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  auto grow = [&](double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x0 = std::min(x0, x);
    y0 = std::min(y0, y);
    x1 = std::max(x1, x);
    y1 = std::max(y1, y);
  };
  for (const auto& l : scenario.truth.landmarks) grow(l.x, l.y);
  for (const auto& ps : scenario.truth.poses)
    for (const auto& p : ps) grow(p.x, p.y);
  for (const auto& o : outcomes) {
    for (const auto& l : o.landmarks) grow(l.x, l.y);
    for (const auto& ps : o.poses)
      for (const auto& p : ps) grow(p.x, p.y);
  }
  if (x0 > x1) x0 = y0 = -1, x1 = y1 = 1;
  const double margin = 0.05 * std::max(x1 - x0, y1 - y0) + 1e-9;
  x0 -= margin, y0 -= margin, x1 += margin, y1 += margin;
  const double panel = 560, legend_h = 110;
  const double scale = panel / std::max(x1 - x0, y1 - y0);
  const std::size_t panels = std::max<std::size_t>(1, outcomes.size());
  const MethodOutcome* radio = nullptr;  // the first run over the radio draws the links strip
  for (const MethodOutcome& o : outcomes)
    if (o.radio && radio == nullptr) radio = &o;
  const std::size_t n = scenario.robots.size();
  const double strip_h = radio != nullptr ? 50.0 + 14.0 * double(n * (n - 1) / 2) : 0.0;
  const double width = panel * panels + 20 * (panels + 1), height = panel + legend_h + 40 + strip_h;
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" font-family=\"sans-serif\">\n",
               width, height);
  std::fprintf(f, "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n");
  for (std::size_t k = 0; k < panels; ++k) {
    const double ox = 20 + k * (panel + 20), oy = 40;
    auto X = [&](double x) { return ox + (x - x0) * scale; };
    auto Y = [&](double y) { return oy + panel - (y - y0) * scale; };  // y up
    const MethodOutcome* o = k < outcomes.size() ? &outcomes[k] : nullptr;
    std::string title = o ? o->name : std::string("scenario");
    if (o && o->error_aligned.ok) {
      char buf[128];
      std::snprintf(buf, sizeof buf, " — mean landmark error %.3f m, %.0f ms", o->error_aligned.mean, o->total_ms);
      title += buf;
    }
    std::fprintf(f, "<text x=\"%.1f\" y=\"25\" font-size=\"16\">%s</text>\n", ox, title.c_str());
    std::fprintf(f, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"#999\"/>\n", ox, oy,
                 panel, panel);
    // Truth trajectories (thin grey) and truth landmarks (open grey circles).
    for (const auto& ps : scenario.truth.poses) {
      if (ps.empty()) continue;
      std::fprintf(f, "<polyline fill=\"none\" stroke=\"#bbb\" stroke-width=\"1\" points=\"");
      for (const auto& p : ps) std::fprintf(f, "%.1f,%.1f ", X(p.x), Y(p.y));
      std::fprintf(f, "\"/>\n");
    }
    for (const auto& l : scenario.truth.landmarks)
      std::fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"4\" fill=\"none\" stroke=\"#666\"/>\n", X(l.x), Y(l.y));
    if (o != nullptr) {
      for (std::size_t r = 0; r < o->poses.size(); ++r) {
        if (o->poses[r].empty()) continue;
        std::fprintf(f, "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"1.5\" points=\"", kColours[r % 8]);
        for (const auto& p : o->poses[r]) std::fprintf(f, "%.1f,%.1f ", X(p.x), Y(p.y));
        std::fprintf(f, "\"/>\n");
      }
      for (const auto& l : o->landmarks) {
        const double cx = X(l.x), cy = Y(l.y);
        std::fprintf(f, "<path d=\"M%.1f %.1fL%.1f %.1fM%.1f %.1fL%.1f %.1f\" stroke=\"black\" stroke-width=\"1.5\"/>\n",
                     cx - 3, cy - 3, cx + 3, cy + 3, cx - 3, cy + 3, cx + 3, cy - 3);
      }
    }
    // Scale bar: a round length near a fifth of the panel.
    const double target = (x1 - x0) / 5;
    double bar = std::pow(10.0, std::floor(std::log10(target)));
    if (bar * 5 <= target) bar *= 5;
    else if (bar * 2 <= target) bar *= 2;
    std::fprintf(f, "<path d=\"M%.1f %.1fh%.1f\" stroke=\"black\" stroke-width=\"3\"/>\n", ox + 10, oy + panel - 12, bar * scale);
    std::fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"12\">%g m</text>\n", ox + 14 + bar * scale, oy + panel - 8, bar);
  }
  // Legend.
  const double ly = panel + 70;
  std::fprintf(f, "<circle cx=\"30\" cy=\"%.1f\" r=\"4\" fill=\"none\" stroke=\"#666\"/><text x=\"40\" y=\"%.1f\" font-size=\"13\">true landmark</text>\n", ly, ly + 4);
  std::fprintf(f, "<path d=\"M147 %.1fl6 6M147 %.1fl6 -6\" stroke=\"black\" stroke-width=\"1.5\"/><text x=\"160\" y=\"%.1f\" font-size=\"13\">estimated landmark</text>\n", ly - 3, ly + 3, ly + 4);
  std::fprintf(f, "<path d=\"M300 %.1fh24\" stroke=\"#bbb\"/><text x=\"330\" y=\"%.1f\" font-size=\"13\">true trajectory</text>\n", ly, ly + 4);
  // Robots on rows of their own, six to a row so a single panel holds them.
  const double ry = ly + 24;
  for (std::size_t r = 0; r < scenario.robots.size() && r < 8; ++r) {
    const double rx = 30.0 + 90 * (r % 6), rrow = ry + 20 * (r / 6);
    std::fprintf(f, "<path d=\"M%.1f %.1fh24\" stroke=\"%s\" stroke-width=\"2\"/><text x=\"%.1f\" y=\"%.1f\" font-size=\"13\">robot %d</text>\n",
                 rx, rrow, kColours[r % 8], rx + 28, rrow + 4, scenario.robots[r].id);
  }
  std::fprintf(f, "<text x=\"30\" y=\"%.1f\" font-size=\"12\" fill=\"#555\">all in robot 0's frame; estimates as solved (no alignment)</text>\n", ry + 44);
  if (radio != nullptr) writeLinkStrip(f, *radio, scenario, 20, panel + legend_h + 40, width - 40);
  std::fprintf(f, "</svg>\n");
  return std::fclose(f) == 0;
}

}  // namespace ddfsam::sim::cli
