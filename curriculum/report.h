// report.html: one self-contained static page for a run directory (no scripts, no external
// resources: styles inline, training curves as inline SVG drawn from train.csv).
//
// Sections (element ids in parentheses): the run's configuration (config), the final metrics
// (final-metrics; "not finished" while the run is incomplete), the target-task learning curve
// (curve: DIR/curve.csv), the curriculum (curriculum), one
// section per subtask (subtask-<n>) with the evaluator's decision and every candidate
// (candidate-<n>-<k>: state and failure reason, goal ranges, reward code, compile log, training
// curves, evaluation statistics), and the timing of the last process (timing).
//
// Reads the files only (never modifies the run), so it is safe on a run in progress; missing
// files are shown as missing.
#pragma once

#include <string>
#include <vector>

namespace curricullm {

// The page's HTML for run directory `dir`. Throws std::runtime_error when `dir` holds no
// config.json (not a run directory).
std::string render_report(const std::string& dir);
// Writes DIR/report.html atomically; returns its path. Files of the run that exist but do not
// parse (damaged: the run's writers replace files atomically) are listed at the top of the page
// and, when `damaged` is given, returned there ("DIR/metrics.json: not valid JSON (...)").
std::string write_report(const std::string& dir, std::vector<std::string>* damaged = nullptr);

// "<svg ...>" line chart of ys over xs (empty series give a "no data" box).
std::string svg_line_chart(const std::string& title, const std::vector<double>& xs,
                           const std::vector<double>& ys);
// One line of a multi-series chart, with an optional band (lo/hi, same length as y, e.g. the
// mean +- std over seeds).
struct ChartSeries {
  std::string name;
  std::vector<double> x, y, lo, hi;
};
// "<svg ...>" chart of several series (colours by index, a legend, shaded bands, axis labels);
// `x_label` names the x axis. No scripts, no external resources.
std::string svg_series_chart(const std::string& title, const std::string& x_label,
                             const std::vector<ChartSeries>& series, int width = 460,
                             int height = 280);
// The run's learning curve section (DIR/curve.csv): one chart per column against the lineage's
// env steps, and the points as a table; the success_rate column only when `has_success` (the
// env has a success test; without one the column holds zeros).
std::string run_curve_section(const std::string& dir, bool has_success);
// &, <, >, " escaped.
std::string html_escape(const std::string& text);

}  // namespace curricullm
