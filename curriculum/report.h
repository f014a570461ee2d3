// report.html: one self-contained static page for a run directory (no scripts, no external
// resources: styles inline, training curves as inline SVG drawn from train.csv).
//
// Sections (element ids in parentheses): the run's configuration (config), the final metrics
// (final-metrics; "not finished" while the run is incomplete), the curriculum (curriculum), one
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
// Writes DIR/report.html atomically; returns its path.
std::string write_report(const std::string& dir);

// "<svg ...>" line chart of ys over xs (empty series give a "no data" box).
std::string svg_line_chart(const std::string& title, const std::vector<double>& xs,
                           const std::vector<double>& ys);
// &, <, >, " escaped.
std::string html_escape(const std::string& text);

}  // namespace curricullm
