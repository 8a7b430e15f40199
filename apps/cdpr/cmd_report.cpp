// `cdpr report paths --out DIR [--title T] [--exaggerate K] [--on-path-mm D] LABEL=SHAPE:ARGS:CSV...`:
// path errors of runs recorded with `cdpr ctl --record` (the demo's "before / after
// calibration" tables), as DIR/paths.md, DIR/paths.png and the Markdown table on stdout.
//
// Semantics (README "cdpr report paths"):
// - SHAPE:ARGS is the desired path: circle:CX,CY,R | square:CX,CY,SIDE | line:X1,Y1,X2,Y2 |
//   path:FILE.csv (a polyline, header x_mm,y_mm). CSV is the recording (everything after the
//   second ':', so it may contain ':').
// - Points: rows with measured_valid = 1 whose planned pose is within --on-path-mm of the
//   desired path (rows without a planned pose count too): this leaves out the approach from
//   wherever the effector was to the start of the shape. Error = distance to the closest point
//   of the whole path (control/path_error.hpp).
// - Runs with the same desired path share a plot panel; the group of a run is its label up to
//   the first '-' ("before-circle-3" -> "before"): one colour per group in every panel, and a
//   pooled row per group and path in the table when a group has several runs of it.
// - The plot draws measured points at closest + K (measured - closest): deviations from the
//   path K times enlarged (K stated in the figure and in paths.md; auto = the largest of
//   1, 2, 5, 10, ... for which K x the worst run's RMS stays within 12 % of the shape's size).
// Exit 0; 1 when a run has no usable point; 2 for bad arguments or an unreadable / bad CSV.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "command.hpp"
#include "cdpr/control/path.hpp"
#include "cdpr/control/path_error.hpp"
#include "cdpr/io/command_client.hpp"

namespace cdpr::cli {

namespace {

struct ReportArgs {
  std::string out;
  std::string title = "Path errors measured by the camera";
  double exaggerate = 0;  // 0: automatic
  double on_path_mm = 0.5;
  std::vector<std::string> runs;
};

struct Run {
  std::string label;
  std::string group;
  std::string path_key;  // shape:args as normalised text; equal keys share a panel
  control::Path path;
  std::vector<Eigen::Vector2d> points;  // measured, on the shape
  std::size_t rows = 0;                 // rows in the file
  control::PathErrorStats err;
  control::PathErrorStats true_err;  // the simulator's true poses at the same frames (count 0: none)
};

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::vector<double> numbers(const std::string& spec, const std::string& text, std::size_t n) {
  std::vector<double> v;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = text.find(',', start);
    const std::string w = text.substr(start, c == std::string::npos ? std::string::npos : c - start);
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(w, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (w.empty() || used != w.size() || !std::isfinite(x)) {
      throw UsageError("report paths: " + spec + ": '" + w + "' is not a number");
    }
    v.push_back(x);
    if (c == std::string::npos) break;
    start = c + 1;
  }
  if (v.size() != n) {
    throw UsageError("report paths: " + spec + ": expected " + std::to_string(n) + " comma-separated numbers, got " +
                     std::to_string(v.size()));
  }
  return v;
}

control::Path need(Result<control::Path> p, const std::string& spec) {
  if (!p) throw UsageError("report paths: " + spec + ": " + p.error().message);
  return std::move(*p);
}

std::string key_of(const std::string& shape, const std::vector<double>& v) {
  std::string k = shape;
  for (std::size_t i = 0; i < v.size(); ++i) k.append(i == 0 ? " " : ",").append(fmt("%g", v[i]));
  return k;
}

Run parse_run(const std::string& spec, double on_path_mm) {
  const std::string usage = "expected LABEL=SHAPE:ARGS:CSV, e.g. before-circle=circle:470,450,50:rec1.csv";
  const std::size_t eq = spec.find('=');
  const std::size_t c1 = eq == std::string::npos ? std::string::npos : spec.find(':', eq + 1);
  const std::size_t c2 = c1 == std::string::npos ? std::string::npos : spec.find(':', c1 + 1);
  if (eq == 0 || c2 == std::string::npos || c2 + 1 >= spec.size()) {
    throw UsageError("report paths: '" + spec + "': " + usage);
  }
  Run r;
  r.label = spec.substr(0, eq);
  const std::size_t dash = r.label.find('-');
  r.group = dash == std::string::npos || dash == 0 ? r.label : r.label.substr(0, dash);
  const std::string shape = spec.substr(eq + 1, c1 - eq - 1);
  const std::string args = spec.substr(c1 + 1, c2 - c1 - 1);
  const std::string csv = spec.substr(c2 + 1);
  if (shape == "circle") {
    const auto v = numbers(spec, args, 3);
    r.path = need(control::make_circle({v[0], v[1]}, v[2]), spec);
    r.path_key = key_of(shape, v);
  } else if (shape == "square") {
    const auto v = numbers(spec, args, 3);
    r.path = need(control::make_square({v[0], v[1]}, v[2]), spec);
    r.path_key = key_of(shape, v);
  } else if (shape == "line") {
    const auto v = numbers(spec, args, 4);
    r.path = control::make_line({v[0], v[1]}, {v[2], v[3]});
    r.path_key = key_of(shape, v);
  } else if (shape == "path") {
    auto pts = control::read_polyline_csv(args);
    if (!pts) throw UsageError("report paths: " + pts.error().message);
    r.path = need(control::make_polyline(*pts), spec);
    r.path_key = "path " + std::filesystem::path(args).filename().string();
  } else {
    throw UsageError("report paths: '" + spec + "': unknown shape '" + shape + "' (circle, square, line, path)");
  }
  auto rows = io::read_record_csv(csv);
  if (!rows) throw UsageError("report paths: " + rows.error().message);
  r.rows = rows->size();
  std::vector<Eigen::Vector2d> true_points;
  for (const auto& row : *rows) {
    if (!row.measured_valid) continue;
    if (row.planned_valid &&
        control::closest_point(r.path, {row.planned_x_mm, row.planned_y_mm}).distance_mm > on_path_mm)
      continue;
    r.points.emplace_back(row.x_mm, row.y_mm);
    if (row.true_valid) true_points.emplace_back(row.true_x_mm, row.true_y_mm);
  }
  r.err = control::path_error(r.path, r.points);
  r.true_err = control::path_error(r.path, true_points);
  return r;
}

// ---------------------------------------------------------------------------------------------
// Table

struct TableRow {
  std::string run, path;
  control::PathErrorStats err, true_err;
};

void append_stats(std::string& t, const control::PathErrorStats& e) {
  const bool any = e.count > 0;
  t.append(" | ").append(any ? fmt("%.3f", e.rms_mm) : "-");
  t.append(" | ").append(any ? fmt("%.3f", e.max_mm) : "-");
}

// With the simulator's truth in any recording, two more columns: the true error of the same frames.
std::string markdown(const std::vector<TableRow>& rows) {
  const bool truth = std::any_of(rows.begin(), rows.end(), [](const TableRow& r) { return r.true_err.count > 0; });
  std::string t = truth ? "| run | path | points | RMS mm | max mm | true RMS mm | true max mm |\n"
                          "|---|---|---|---|---|---|---|\n"
                        : "| run | path | points | RMS mm | max mm |\n|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    t.append("| ").append(r.run).append(" | ").append(r.path).append(" | ").append(std::to_string(r.err.count));
    append_stats(t, r.err);
    if (truth) append_stats(t, r.true_err);
    t.append(" |\n");
  }
  return t;
}

std::vector<std::string> ordered_unique(const std::vector<Run>& runs, std::string Run::*field) {
  std::vector<std::string> v;
  for (const auto& r : runs) {
    if (std::find(v.begin(), v.end(), r.*field) == v.end()) v.push_back(r.*field);
  }
  return v;
}

std::vector<TableRow> table_rows(const std::vector<Run>& runs) {
  std::vector<TableRow> rows;
  for (const auto& r : runs) rows.push_back({r.label, r.path_key, r.err, r.true_err});
  for (const auto& key : ordered_unique(runs, &Run::path_key)) {
    for (const auto& g : ordered_unique(runs, &Run::group)) {
      std::vector<double> pooled, pooled_true;
      int n = 0;
      for (const auto& r : runs) {
        if (r.path_key != key || r.group != g) continue;
        ++n;
        pooled.insert(pooled.end(), r.err.distance_mm.begin(), r.err.distance_mm.end());
        pooled_true.insert(pooled_true.end(), r.true_err.distance_mm.begin(), r.true_err.distance_mm.end());
      }
      if (n > 1)
        rows.push_back({"**" + g + "** (" + std::to_string(n) + " runs)", key, control::summarize_distances(pooled),
                        control::summarize_distances(pooled_true)});
    }
  }
  return rows;
}

// ---------------------------------------------------------------------------------------------
// Plot

double nice_at_most(double x) {  // largest 1, 2, 5 x 10^k not above x
  if (!(x > 0) || !std::isfinite(x)) return 1;
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0}) {
    if (m * p <= x * (1 + 1e-12)) return m * p;
  }
  return p;
}

const cv::Scalar kGroupColours[] = {{30, 90, 230}, {200, 110, 20}, {40, 160, 40}, {170, 40, 170}, {0, 170, 200}, {90, 90, 90}};
const cv::Scalar kBlack(0, 0, 0), kGrey(170, 170, 170), kLight(235, 235, 235), kWhite(255, 255, 255);
constexpr int kShift = 4;  // 1/16 px sub-pixel drawing

cv::Point sub(double x, double y) { return {static_cast<int>(std::lround(x * 16)), static_cast<int>(std::lround(y * 16))}; }

void text(cv::Mat& img, const std::string& s, int x, int y, double scale, const cv::Scalar& c, int thick = 1) {
  cv::putText(img, s, {x, y}, cv::FONT_HERSHEY_SIMPLEX, scale, c, thick, cv::LINE_AA);
}

int text_width(const std::string& s, double scale) {
  int base = 0;
  return cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width;
}

struct Box {
  double x0, y0, x1, y1;
};

Box bounds(const control::Path& p) {
  Box b{p.start_mm.x(), p.start_mm.y(), p.start_mm.x(), p.start_mm.y()};
  const double len = p.length_mm();
  const int n = std::max(8, static_cast<int>(len));
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d q = p.point(len * i / n);
    b.x0 = std::min(b.x0, q.x());
    b.y0 = std::min(b.y0, q.y());
    b.x1 = std::max(b.x1, q.x());
    b.y1 = std::max(b.y1, q.y());
  }
  return b;
}

// Panel title at x: the path, then each group's pooled errors (one line each, the first three).
void draw_panel_title(cv::Mat& img, int x, int oy, const std::string& key, const std::vector<const Run*>& runs,
                      const std::vector<std::string>& groups) {
  text(img, key, x, oy + 22, 0.6, kBlack, 1);
  int line_y = oy + 42;
  for (const auto& g : groups) {
    std::vector<double> pooled;
    for (const Run* r : runs) {
      if (r->group == g) pooled.insert(pooled.end(), r->err.distance_mm.begin(), r->err.distance_mm.end());
    }
    if (pooled.empty() || line_y > oy + 74) continue;
    const control::PathErrorStats s = control::summarize_distances(pooled);
    const auto gi = static_cast<std::size_t>(std::find(groups.begin(), groups.end(), g) - groups.begin());
    cv::circle(img, {x + 4, line_y - 4}, 4, kGroupColours[gi % std::size(kGroupColours)], cv::FILLED, cv::LINE_AA);
    text(img, g + ": RMS " + fmt("%.3f", s.rms_mm) + " mm, max " + fmt("%.3f", s.max_mm) + " mm, " +
                  std::to_string(s.count) + " points",
         x + 14, line_y, 0.45, kBlack, 1);
    line_y += 16;
  }
}

void draw_panel(cv::Mat& img, int ox, int oy, const std::string& key, const std::vector<const Run*>& runs,
                const std::vector<std::string>& groups, double k) {
  constexpr int kPlot = 500, kLeft = 70, kTop = 90;
  const control::Path& path = runs.front()->path;
  const Box b = bounds(path);
  const double extent = std::max({b.x1 - b.x0, b.y1 - b.y0, 1.0});
  const double half = extent * 0.5 * 1.3;  // 15 % margin around the shape for the enlarged deviations
  const double cx = 0.5 * (b.x0 + b.x1), cy = 0.5 * (b.y0 + b.y1);
  const double px_per_mm = kPlot / (2 * half);
  const int px0 = ox + kLeft, py0 = oy + kTop;
  auto to_px = [&](const Eigen::Vector2d& q) {  // world frame: +x right, +y down, as the camera sees it
    return Eigen::Vector2d(px0 + (q.x() - (cx - half)) * px_per_mm, py0 + (q.y() - (cy - half)) * px_per_mm);
  };

  draw_panel_title(img, ox + kLeft, oy, key, runs, groups);

  // Grid and axes in mm.
  cv::rectangle(img, {px0, py0}, {px0 + kPlot, py0 + kPlot}, kWhite, cv::FILLED);
  const double step = nice_at_most(2 * half / 5);
  for (double v = std::ceil((cx - half) / step) * step; v <= cx + half; v += step) {
    const double x = to_px({v, cy}).x();
    cv::line(img, sub(x, py0), sub(x, py0 + kPlot), kLight, 1, cv::LINE_AA, kShift);
    const std::string s = fmt("%g", v);
    text(img, s, static_cast<int>(x) - text_width(s, 0.4) / 2, py0 + kPlot + 18, 0.4, kBlack);
  }
  for (double v = std::ceil((cy - half) / step) * step; v <= cy + half; v += step) {
    const double y = to_px({cx, v}).y();
    cv::line(img, sub(px0, y), sub(px0 + kPlot, y), kLight, 1, cv::LINE_AA, kShift);
    const std::string s = fmt("%g", v);
    text(img, s, px0 - 8 - text_width(s, 0.4), static_cast<int>(y) + 5, 0.4, kBlack);
  }
  cv::rectangle(img, {px0, py0}, {px0 + kPlot, py0 + kPlot}, kGrey, 1);
  text(img, "x mm", px0 + kPlot - 40, py0 + kPlot + 36, 0.4, kBlack);
  text(img, "y mm (down)", ox + 4, py0 + kPlot + 36, 0.4, kBlack);

  // Measured points, deviations enlarged k times.
  cv::Mat clip = img(cv::Rect(px0, py0, kPlot + 1, kPlot + 1));  // points far off stay inside the plot
  for (const Run* r : runs) {
    const auto gi = static_cast<std::size_t>(std::find(groups.begin(), groups.end(), r->group) - groups.begin());
    const cv::Scalar col = kGroupColours[gi % std::size(kGroupColours)];
    for (const auto& p : r->points) {
      const control::ClosestPoint c = control::closest_point(path, p);
      Eigen::Vector2d q = to_px(c.point_mm + k * (p - c.point_mm)) - Eigen::Vector2d(px0, py0);
      q = q.cwiseMax(-100.0).cwiseMin(kPlot + 100.0);  // far off: drawn (clipped) at the border
      cv::circle(clip, sub(q.x(), q.y()), 2 * 16, col, cv::FILLED, cv::LINE_AA, kShift);
    }
  }

  // Desired path, on top of the points so that it stays visible.
  std::vector<cv::Point> line;
  const double len = path.length_mm();
  const int n = std::max(2, static_cast<int>(len * 2));
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d q = to_px(path.point(len * i / n));
    line.push_back(sub(q.x(), q.y()));
  }
  cv::polylines(img, line, false, kBlack, 1, cv::LINE_AA, kShift);

  // Scale bars: the path's scale, and the error scale (an error of err_mm drawn k times longer).
  const double bar_mm = nice_at_most(extent / 4);
  const int bx = px0 + 12, by = py0 + kPlot - 40;
  cv::line(img, {bx, by}, {bx + static_cast<int>(std::lround(bar_mm * px_per_mm)), by}, kBlack, 2);
  text(img, fmt("%g mm", bar_mm), bx, by - 6, 0.4, kBlack);
  const double err_mm = nice_at_most(extent / 4 / k);
  const int ey = by + 24;
  cv::line(img, {bx, ey}, {bx + static_cast<int>(std::lround(err_mm * k * px_per_mm)), ey}, kGrey, 2);
  text(img, fmt("%g mm error", err_mm) + fmt(" (x%g)", k), bx, ey - 6, 0.4, kBlack);
}

double auto_exaggeration(const std::vector<Run>& runs) {
  double k = 1000;
  for (const auto& r : runs) {
    if (r.err.count == 0 || r.err.rms_mm <= 0) continue;
    const Box b = bounds(r.path);
    const double extent = std::max({b.x1 - b.x0, b.y1 - b.y0, 1.0});
    k = std::min(k, 0.12 * extent / r.err.rms_mm);
  }
  return std::max(1.0, nice_at_most(k));
}

cv::Mat plot(const std::vector<Run>& runs, const std::string& title, double k) {
  constexpr int kPanelW = 600, kPanelH = 650, kHeader = 84, kFooter = 36;
  const auto keys = ordered_unique(runs, &Run::path_key);
  const auto groups = ordered_unique(runs, &Run::group);
  const int w = kPanelW * static_cast<int>(keys.size()), h = kHeader + kPanelH + kFooter;
  cv::Mat img(h, std::max(w, 600), CV_8UC3, cv::Scalar(250, 250, 250));
  text(img, title, 20, 32, 0.8, kBlack, 2);
  // Legend: the desired path, then one colour per group.
  int lx = 20;
  const int ly = 64;
  cv::line(img, {lx, ly - 5}, {lx + 30, ly - 5}, kBlack, 1, cv::LINE_AA);
  text(img, "desired path", lx + 38, ly, 0.5, kBlack);
  lx += 38 + text_width("desired path", 0.5) + 30;
  for (std::size_t i = 0; i < groups.size(); ++i) {
    cv::circle(img, {lx + 6, ly - 5}, 5, kGroupColours[i % std::size(kGroupColours)], cv::FILLED, cv::LINE_AA);
    const std::string s = groups[i] + " (camera)";
    text(img, s, lx + 18, ly, 0.5, kBlack);
    lx += 18 + text_width(s, 0.5) + 30;
  }
  for (std::size_t p = 0; p < keys.size(); ++p) {
    std::vector<const Run*> in;
    for (const auto& r : runs) {
      if (r.path_key == keys[p]) in.push_back(&r);
    }
    draw_panel(img, static_cast<int>(p) * kPanelW, kHeader, keys[p], in, groups, k);
  }
  text(img,
       "Camera-measured effector positions; their distance from the desired path drawn " + fmt("%g", k) +
           " times enlarged. World frame, mm (+y down, as the camera sees the robot).",
       20, h - 14, 0.45, kBlack);
  return img;
}

void run_report(const ReportArgs& a, Context& ctx) {
  if (a.runs.empty()) throw UsageError("report paths: give at least one LABEL=SHAPE:ARGS:CSV");
  if (!(a.on_path_mm > 0) || !std::isfinite(a.on_path_mm)) throw UsageError("report paths: --on-path-mm must be positive");
  if (a.exaggerate < 0 || !std::isfinite(a.exaggerate)) throw UsageError("report paths: --exaggerate must be >= 0");
  std::vector<Run> runs;
  for (const auto& spec : a.runs) {
    Run r = parse_run(spec, a.on_path_mm);
    for (const auto& o : runs) {
      if (o.label == r.label) throw UsageError("report paths: label '" + r.label + "' given twice");
    }
    runs.push_back(std::move(r));
  }
  const double k = a.exaggerate > 0 ? a.exaggerate : auto_exaggeration(runs);

  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) throw UsageError("report paths: cannot create " + a.out + ": " + ec.message());
  const std::string table = markdown(table_rows(runs));
  const std::string md_file = (std::filesystem::path(a.out) / "paths.md").string();
  const std::string png_file = (std::filesystem::path(a.out) / "paths.png").string();
  std::string md = "# ";
  md.append(a.title).append("\n\n");
  md.append("Path error: the distance of every camera-measured effector position to the closest point of the "
            "desired path, in mm (rows with the effector seen, while the planned pose was on the path: within ");
  md.append(fmt("%g", a.on_path_mm)).append(" mm).");
  if (table.find("true RMS") != std::string::npos) {
    md.append(" On the simulator, the true columns are the same frames judged by where the robot really was "
              "(the simulator's truth), not by what the camera measured.");
  }
  md.append("\n\n").append(table);
  md.append("\n![desired and camera-measured paths](paths.png)\n\n");
  md.append("In the plot, deviations from the desired path are drawn ").append(fmt("%g", k)).append(" times enlarged.\n");
  {
    std::ofstream f(md_file, std::ios::trunc);
    f << md;
    if (!f.flush()) throw UsageError("report paths: cannot write " + md_file);
  }
  if (!cv::imwrite(png_file, plot(runs, a.title, k))) throw UsageError("report paths: cannot write " + png_file);
  std::fputs(table.c_str(), stdout);
  std::fflush(stdout);
  ctx.exit_code = 0;
  for (const auto& r : runs) {
    if (r.err.count == 0) {
      std::cerr << "cdpr: report paths: " << r.label << ": no measured point on the path (" << r.rows << " rows)\n";
      ctx.exit_code = 1;
    }
  }
}

}  // namespace

void add_report_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<ReportArgs>();
  CLI::App* cmd = app.add_subcommand("report", "Reports from recorded runs");
  cmd->require_subcommand(1);
  CLI::App* paths = cmd->add_subcommand(
      "paths",
      "Path errors of runs recorded with `cdpr ctl --record`: DIR/paths.md, DIR/paths.png, table on stdout.\n"
      "  RUN = LABEL=SHAPE:ARGS:CSV, SHAPE:ARGS = circle:CX,CY,R | square:CX,CY,SIDE | line:X1,Y1,X2,Y2 |\n"
      "  path:FILE.csv. Runs of the same path share a panel; a run's group (colour) is its label up to\n"
      "  the first '-' (before-circle-3: before).");
  paths->add_option("--out", a->out, "output folder (created)")->required();
  paths->add_option("--title", a->title, "title of the table and the plot")->capture_default_str();
  paths->add_option("--exaggerate", a->exaggerate, "draw deviations this many times enlarged (0: automatic)")
      ->capture_default_str();
  paths->add_option("--on-path-mm", a->on_path_mm,
                    "use rows whose planned pose is this close to the path (leaves out the approach)")
      ->capture_default_str();
  paths->add_option("runs", a->runs, "LABEL=SHAPE:ARGS:CSV ...")->required();
  paths->callback([a, &ctx] { run_report(*a, ctx); });
}

}  // namespace cdpr::cli
