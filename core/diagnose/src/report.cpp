// The diagnosis report (diagnose/report.hpp): the HTML page with its inline SVG charts drawn by
// a small Chart class below, and the text ranking. The JSON document is in report_json.cpp.
#include "rotorbench/diagnose/report.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "rotorbench/io/text_file.hpp"
#include "utf8.hpp"

namespace rb::diag {

const char* toString(Verdict v) {
  switch (v) {
    case Verdict::Supported: return "supported";
    case Verdict::NotSupported: return "not supported";
    case Verdict::NotIdentifiable: return "not identifiable";
  }
  return "unknown";
}

const char* verdictColour(Verdict v) {
  switch (v) {
    case Verdict::Supported: return "#2e7d32";
    case Verdict::NotSupported: return "#757575";
    case Verdict::NotIdentifiable: return "#ef8f00";
  }
  return "#000000";
}

PlotLine decimateMinMax(const std::vector<double>& x, const std::vector<double>& y, double x0,
                        double x1, std::size_t columns) {
  const std::size_t n = std::min(x.size(), y.size());
  PlotLine out;
  if (n <= 2 * columns || !(x1 > x0)) {
    out.x.assign(x.begin(), x.begin() + static_cast<long>(n));
    out.y.assign(y.begin(), y.begin() + static_cast<long>(n));
    return out;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double per_x = static_cast<double>(columns) / (x1 - x0);
  std::size_t i = 0;
  while (i < n) {
    // One column: the samples [i, j) whose x falls into the same column as x[i].
    const double c = std::clamp(std::floor((x[i] - x0) * per_x), 0.0, static_cast<double>(columns - 1));
    std::size_t j = i, lo = n, hi = n;
    for (; j < n; ++j) {
      const double cj = std::clamp(std::floor((x[j] - x0) * per_x), 0.0, static_cast<double>(columns - 1));
      if (cj != c) break;
      if (!std::isfinite(y[j])) continue;
      if (lo == n || y[j] < y[lo]) lo = j;
      if (hi == n || y[j] > y[hi]) hi = j;
    }
    if (lo == n) {
      // Nothing finite in this column: break the line (once).
      if (!out.y.empty() && std::isfinite(out.y.back())) {
        out.x.push_back(x[i]);
        out.y.push_back(nan);
      }
    } else {
      const std::size_t a = std::min(lo, hi), b = std::max(lo, hi);
      out.x.push_back(x[a]);
      out.y.push_back(y[a]);
      if (b != a) {
        out.x.push_back(x[b]);
        out.y.push_back(y[b]);
      }
    }
    i = std::max(j, i + 1);
  }
  return out;
}

namespace {

using detail::appendUtf8;
using detail::nextCodePoint;

// ---------------------------------------------------------------- text

// HTML text or attribute value: markup characters as entities, control characters as spaces,
// invalid UTF-8 as U+FFFD.
std::string esc(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const char32_t cp = nextCodePoint(s, i);
    switch (cp) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: appendUtf8(out, (cp < 0x20 && cp != '\n') || cp == 0x7F ? U' ' : cp);
    }
  }
  return out;
}

// A number for people: 4 significant digits; NaN and infinities as a dash.
std::string num(double v, int digits = 4) {
  if (!std::isfinite(v)) return "&#8211;";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// An SVG coordinate (0.1 px is finer than any screen needs).
std::string px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::string joined(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

// ---------------------------------------------------------------- SVG charts

// An axis range widened to "nice" ticks (1, 2 or 5 times a power of ten), about `target` of them.
struct Axis {
  double lo = 0.0, hi = 1.0, step = 0.2;
  std::vector<double> ticks;

  static Axis nice(double lo, double hi, int target) {
    if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0.0, hi = 1.0;
    if (hi - lo <= 1e-12 * std::max(1.0, std::abs(hi))) {
      const double d = lo == 0.0 ? 1.0 : 0.1 * std::abs(lo);
      lo -= d, hi += d;
    }
    const double raw = (hi - lo) / target, mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double f = raw / mag;
    Axis a;
    a.step = (f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0) * mag;
    const double k0 = std::floor(lo / a.step + 1e-9), k1 = std::ceil(hi / a.step - 1e-9);
    a.lo = k0 * a.step, a.hi = k1 * a.step;
    for (double k = k0; k <= k1; ++k) a.ticks.push_back(k == 0.0 ? 0.0 : k * a.step);
    return a;
  }
  // Tick text with as many decimals as the step needs.
  std::string label(double v) const {
    const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
    const double big = std::max(std::abs(lo), std::abs(hi));
    char buf[40];
    if (decimals > 6 || big >= 1e6)
      std::snprintf(buf, sizeof buf, "%.3g", v);
    else
      std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
  }
};

// An inline SVG chart: a numeric or categorical x axis, a numeric y axis with ticks, and
// shaded spans, bars, lines and labels in data coordinates. Set both axes before drawing.
class Chart {
 public:
  Chart(std::string title, std::string x_label, std::string y_label, int width, int height)
      : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)), w_(width), h_(height) {}

  void xNumeric(double lo, double hi) { x_ = Axis::nice(lo, hi, std::max(2, plotW() / 90)); }
  /// Category i occupies [i, i + 1]; labels are slanted, so the bottom margin grows with them.
  void xCategories(std::vector<std::string> labels) {
    categories_ = std::move(labels);
    x_ = Axis{0.0, std::max<double>(1.0, static_cast<double>(categories_.size())), 1.0, {}};
    std::size_t longest = 0;
    for (const std::string& c : categories_) longest = std::max(longest, std::min<std::size_t>(c.size(), 28));
    bottom_ = 16 + static_cast<int>(3.6 * static_cast<double>(longest));
  }
  void yFit(const std::vector<double>& values, bool with_zero) {
    double lo = with_zero ? 0.0 : std::numeric_limits<double>::infinity(), hi = -lo;
    for (const double v : values)
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    y_ = Axis::nice(lo, hi, std::max(2, plotH() / 40));
  }

  void line(const PlotLine& l, const std::string& colour, double width = 1.2) {
    std::string pts;
    const auto flush = [&] {
      if (!pts.empty())
        front_ += "<polyline class=\"line\" fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"" + num(width) +
                  "\" stroke-linejoin=\"round\" points=\"" + pts + "\"/>\n";
      pts.clear();
    };
    for (std::size_t i = 0; i < std::min(l.x.size(), l.y.size()); ++i) {
      if (!std::isfinite(l.x[i]) || !std::isfinite(l.y[i])) {
        flush();
        continue;
      }
      pts += (pts.empty() ? "" : " ") + px(X(l.x[i])) + "," + px(Y(l.y[i]));
    }
    flush();
  }
  void bar(double x0, double x1, double y0, double y1, const std::string& colour, const std::string& cls,
           const std::string& tip) {
    const double top = std::min(Y(y0), Y(y1)), height = std::abs(Y(y0) - Y(y1));
    front_ += "<rect class=\"" + cls + "\" x=\"" + px(X(x0)) + "\" y=\"" + px(top) + "\" width=\"" +
              px(X(x1) - X(x0)) + "\" height=\"" + px(height) + "\" fill=\"" + colour + "\"><title>" + esc(tip) +
              "</title></rect>\n";
  }
  /// A shaded band over the full plot height, behind everything else.
  void span(double x0, double x1, const std::string& colour, const std::string& tip) {
    const double a = std::clamp(X(x0), X(x_.lo), X(x_.hi)), b = std::clamp(X(x1), X(x_.lo), X(x_.hi));
    back_ += "<rect class=\"span\" x=\"" + px(a) + "\" y=\"" + px(top_) + "\" width=\"" + px(std::max(b - a, 1.0)) +
             "\" height=\"" + px(plotH()) + "\" fill=\"" + colour + "\"><title>" + esc(tip) + "</title></rect>\n";
  }
  void hline(double x0, double x1, double y, const std::string& colour, bool dashed) {
    front_ += "<line x1=\"" + px(X(x0)) + "\" x2=\"" + px(X(x1)) + "\" y1=\"" + px(Y(y)) + "\" y2=\"" + px(Y(y)) +
              "\" stroke=\"" + colour + "\" stroke-width=\"1.2\"" + (dashed ? " stroke-dasharray=\"5 3\"" : "") + "/>\n";
  }
  /// Small text centred at (x, y), moved dy_px down.
  void label(double x, double y, double dy_px, const std::string& text) {
    front_ += "<text class=\"val\" x=\"" + px(X(x)) + "\" y=\"" + px(Y(y) + dy_px) + "\" text-anchor=\"middle\">" +
              esc(text) + "</text>\n";
  }
  void legend(const std::string& text, const std::string& colour) { legend_.emplace_back(text, colour); }
  double xLo() const { return x_.lo; }
  double xHi() const { return x_.hi; }
  int plotW() const { return w_ - left_ - right_; }
  int plotH() const { return h_ - top_ - bottom_; }

  std::string svg(const std::string& id = "") const {
    std::string s = "<svg class=\"chart\"" + (id.empty() ? "" : " id=\"" + id + "\"") + " width=\"" +
                    std::to_string(w_) + "\" height=\"" + std::to_string(h_) + "\" viewBox=\"0 0 " +
                    std::to_string(w_) + " " + std::to_string(h_) + "\" role=\"img\" aria-label=\"" + esc(title_) +
                    "\">\n<rect x=\"0\" y=\"0\" width=\"" + std::to_string(w_) + "\" height=\"" + std::to_string(h_) +
                    "\" fill=\"#ffffff\"/>\n<text class=\"ttl\" x=\"" + std::to_string(left_) + "\" y=\"16\">" +
                    esc(title_) + "</text>\n";
    for (const double t : y_.ticks) {
      s += "<line class=\"grid\" x1=\"" + px(left_) + "\" x2=\"" + px(left_ + plotW()) + "\" y1=\"" + px(Y(t)) +
           "\" y2=\"" + px(Y(t)) + "\"/>\n<text class=\"tick\" x=\"" + px(left_ - 4) + "\" y=\"" + px(Y(t) + 4) +
           "\" text-anchor=\"end\">" + y_.label(t) + "</text>\n";
    }
    const double base = top_ + plotH();
    for (const double t : x_.ticks)
      s += "<line class=\"grid\" x1=\"" + px(X(t)) + "\" x2=\"" + px(X(t)) + "\" y1=\"" + px(top_) + "\" y2=\"" +
           px(base) + "\"/>\n<text class=\"tick\" x=\"" + px(X(t)) + "\" y=\"" + px(base + 14) +
           "\" text-anchor=\"middle\">" + x_.label(t) + "</text>\n";
    for (std::size_t i = 0; i < categories_.size(); ++i) {
      const std::string& c = categories_[i];
      const std::string shown = c.size() > 28 ? c.substr(0, 27) + "\xE2\x80\xA6" : c;
      const double cx = X(static_cast<double>(i) + 0.5);
      s += "<text class=\"tick\" x=\"" + px(cx) + "\" y=\"" + px(base + 12) + "\" text-anchor=\"end\" transform=\"rotate(-35 " +
           px(cx) + " " + px(base + 12) + ")\">" + esc(shown) + "<title>" + esc(c) + "</title></text>\n";
    }
    s += back_ + front_;
    s += "<rect x=\"" + px(left_) + "\" y=\"" + px(top_) + "\" width=\"" + px(plotW()) + "\" height=\"" + px(plotH()) +
         "\" fill=\"none\" stroke=\"#444444\"/>\n";
    s += "<text class=\"axl\" transform=\"translate(14 " + px(top_ + plotH() / 2.0) + ") rotate(-90)\" text-anchor=\"middle\">" +
         esc(y_label_) + "</text>\n";
    if (!x_label_.empty())
      s += "<text class=\"axl\" x=\"" + px(left_ + plotW() / 2.0) + "\" y=\"" + px(h_ - 6) + "\" text-anchor=\"middle\">" +
           esc(x_label_) + "</text>\n";
    // Legend, right-aligned in the title row (7 px per character: the 11 px font's widest average).
    double x = w_ - right_;
    for (const auto& [text, colour] : legend_) x -= 20 + 7.0 * static_cast<double>(text.size());
    for (const auto& [text, colour] : legend_) {
      s += "<rect x=\"" + px(x) + "\" y=\"7\" width=\"10\" height=\"10\" fill=\"" + colour + "\"/>\n<text class=\"tick\" x=\"" +
           px(x + 14) + "\" y=\"16\">" + esc(text) + "</text>\n";
      x += 20 + 7.0 * static_cast<double>(text.size());
    }
    return s + "</svg>\n";
  }

 private:
  double X(double x) const { return left_ + (x - x_.lo) / (x_.hi - x_.lo) * plotW(); }
  double Y(double y) const { return top_ + (y_.hi - y) / (y_.hi - y_.lo) * plotH(); }

  std::string title_, x_label_, y_label_;
  int w_, h_, left_ = 68, right_ = 16, top_ = 26, bottom_ = 40;
  Axis x_, y_;
  std::vector<std::string> categories_;
  std::string back_, front_;
  std::vector<std::pair<std::string, std::string>> legend_;
};

// ---------------------------------------------------------------- HTML sections

constexpr int kWide = 1080, kNarrow = 530;
const char* const kMeasured = "#222222";
const char* const kNominal = "#d62728";
const char* const kAugmented = "#1f77b4";
const char* const kSliceBar = "#5c6bc0";
const char* const kWorst = "#ffe082";

const char* const kCss = R"(<style>
body { font-family: "DejaVu Sans", Arial, sans-serif; font-size: 14px; color: #222; max-width: 1100px;
       margin: 16px auto; padding: 0 10px; }
h1 { font-size: 22px; margin: 4px 0 10px; } h2 { font-size: 18px; margin: 26px 0 8px; border-bottom: 1px solid #ccc; }
h3 { font-size: 15px; margin: 16px 0 4px; }
table { border-collapse: collapse; margin: 6px 0; } td, th { border: 1px solid #ccc; padding: 3px 6px; vertical-align: top; }
th { background: #f0f0f0; text-align: left; } td.n { text-align: right; font-variant-numeric: tabular-nums; }
table.meta td { border: none; padding: 1px 8px 1px 0; }
table.rank { width: 100%; font-size: 13px; } table.rank > tbody > tr > td:nth-child(2) { min-width: 150px; }
table.rank > tbody > tr > td:nth-child(3) { min-width: 170px; } table.params { margin: 0; }
table.params td, table.params th { font-size: 12px; padding: 1px 4px; } table.params td.n { white-space: nowrap; }
tr.dominant td { font-weight: bold; }
.answer { background: #f3f7fb; border: 1px solid #9fb8d0; padding: 8px 14px; margin: 10px 0; }
.answer .top { font-size: 17px; } .answer .none { color: #8a4b00; }
.badge { padding: 1px 6px; border-radius: 3px; white-space: nowrap; }
.v-supported { background: #c8e6c9; } .v-not-supported { background: #e0e0e0; } .v-not-identifiable { background: #ffe0b2; }
.small { font-size: 12px; color: #555; } .bound { color: #b00020; font-weight: bold; }
.charts { display: flex; flex-wrap: wrap; gap: 8px; }
svg.chart { display: block; margin: 4px 0; } svg text { font-family: "DejaVu Sans", Arial, sans-serif; }
svg .ttl { font-size: 13px; font-weight: bold; } svg .tick, svg .val { font-size: 11px; } svg .axl { font-size: 12px; }
svg .grid { stroke: #e4e4e4; stroke-width: 1; }
</style>
)";

std::string cell(const std::string& html, bool numeric = false) {
  return numeric ? "<td class=\"n\">" + html + "</td>" : "<td>" + html + "</td>";
}

std::string headRow(const std::vector<const char*>& names) {
  std::string s = "<tr>";
  for (const char* n : names) s += std::string("<th>") + n + "</th>";
  return s + "</tr>\n";
}

std::string badge(Verdict v) {
  std::string cls = toString(v);
  std::replace(cls.begin(), cls.end(), ' ', '-');
  return "<span class=\"badge v-" + cls + "\">" + toString(v) + "</span>";
}

double noiseOf(const DiagnosisResult& r, const Channel& channel) {
  for (const ChannelGap& g : r.nominal)
    if (g.channel == channel) return g.before.noise_floor;
  return std::numeric_limits<double>::quiet_NaN();
}

std::string withUnit(const std::string& what, const std::string& unit) {
  return unit.empty() ? what : what + " [" + unit + "]";
}

std::string answerSection(const DiagnosisResult& r) {
  std::string h = "<section class=\"answer\">\n<h2>Answer</h2>\n";
  const CandidateResult* top = nullptr;
  for (const CandidateResult& c : r.ranked)
    if (c.name == r.top_effect) top = &c;
  if (r.top_effect.empty()) {
    h += "<p class=\"top none\">No candidate explains the gap.</p>\n";
  } else {
    h += "<p class=\"top\">Top effect: <b>" + esc(r.top_effect) + "</b>";
    if (top)
      h += " &#8211; " + esc(top->description) + "; held-out " + esc(r.dominantName()) + " gap reduced by " +
           num(top->heldout_reduction_pct, 3) + " %";
    h += "</p>\n";
  }
  h += "<p>" + esc(r.summary) + "</p>\n</section>\n";
  return h;
}

std::string metaTable(const DiagnosisResult& r) {
  const auto row = [](const char* k, const std::string& v) {
    return "<tr><td><b>" + std::string(k) + "</b></td><td>" + v + "</td></tr>\n";
  };
  return "<table class=\"meta\">\n" + row("Vehicle", esc(r.vehicle)) + row("Training logs", esc(joined(r.train_logs, ", "))) +
         row("Held-out logs", esc(joined(r.holdout_logs, ", "))) + row("Split", esc(r.split)) +
         row("Method", esc(r.method)) + row("Time offset", num(r.time_offset_s) + " s") +
         row("Dominant channel", esc(r.dominantName())) + row("Run time", num(r.seconds, 3) + " s") + "</table>\n";
}

std::string nominalSection(const DiagnosisResult& r) {
  std::string h = "<h2 id=\"where\">Where the gap lies: nominal model on held-out data</h2>\n"
                  "<p class=\"small\">NRMSE = RMSE / std(measured); fit % as MATLAB compare; Theil U1 with its "
                  "bias / variance / covariance shares; baselines: RMSE of predicting zero and of predicting the "
                  "measured mean; noise floor: estimated RMS of the measurement noise.</p>\n<table>\n";
  h += headRow({"channel", "unit", "n", "RMSE", "NRMSE", "fit %", "Theil U", "U bias", "U var", "U cov",
                "zero baseline", "mean baseline", "noise floor"});
  for (const ChannelGap& c : r.nominal) {
    const GapMetrics& g = c.before;
    h += std::string(c.channel == r.dominant_channel ? "<tr class=\"dominant\">" : "<tr>") + cell(esc(c.channel.name())) +
         cell(esc(c.channel.unit())) + cell(std::to_string(g.n), true) + cell(num(g.rmse), true) + cell(num(g.nrmse), true) +
         cell(num(g.fit_pct), true) + cell(num(g.theil_u), true) + cell(num(g.theil_bias), true) +
         cell(num(g.theil_variance), true) + cell(num(g.theil_covariance), true) + cell(num(g.rmse_zero), true) +
         cell(num(g.rmse_mean), true) + cell(num(g.noise_floor), true) + "</tr>\n";
  }
  return h + "</table>\n";
}

// Held-out reduction per candidate, best first, one bar each, coloured by verdict; the dashed
// line is the most any model can achieve: the gap down to the noise floor.
std::string waterfall(const DiagnosisResult& r) {
  Chart c("Held-out gap reduction per candidate (each alone)", "",
          "reduction of " + r.dominantName() + " RMSE [%]", kWide, 300);
  std::vector<std::string> names;
  std::vector<double> values;
  for (const CandidateResult& k : r.ranked) names.push_back(k.name), values.push_back(k.heldout_reduction_pct);
  double limit = std::numeric_limits<double>::quiet_NaN();
  for (const ChannelGap& g : r.nominal)
    if (g.channel == r.dominant_channel && g.before.rmse > 0.0)
      limit = 100.0 * (g.before.rmse - g.before.noise_floor) / g.before.rmse;
  values.push_back(limit);
  c.xCategories(names);
  c.yFit(values, true);
  for (std::size_t i = 0; i < r.ranked.size(); ++i) {
    const CandidateResult& k = r.ranked[i];
    const double v = k.heldout_reduction_pct, x = static_cast<double>(i);
    if (!std::isfinite(v)) {
      c.label(x + 0.5, 0.0, -4, "n/a");
      continue;
    }
    c.bar(x + 0.15, x + 0.85, 0.0, v, verdictColour(k.verdict), "bar wf-bar",
          k.name + ": " + num(v, 3) + " %, " + toString(k.verdict));
    c.label(x + 0.5, v, v >= 0 ? -4 : 13, num(v, 3) + " %");
  }
  c.hline(c.xLo(), c.xHi(), 0.0, "#444444", false);
  if (std::isfinite(limit)) {
    c.hline(c.xLo(), c.xHi(), limit, "#1f77b4", true);
    c.legend("noise floor limit", "#1f77b4");
  }
  for (const Verdict v : {Verdict::Supported, Verdict::NotSupported, Verdict::NotIdentifiable})
    c.legend(toString(v), verdictColour(v));
  return c.svg("waterfall");
}

std::string paramsTable(const CandidateResult& c) {
  if (c.params.empty()) return "<span class=\"small\">(switch only)</span>";
  std::string h = "<table class=\"params\">" + headRow({"parameter", "nominal", "estimate &#177; &#963;", "95 % CI", "bounds"});
  for (const ParamEstimate& p : c.params) {
    const std::string u = p.unit.empty() || p.unit == "1" ? "" : " " + esc(p.unit);
    h += "<tr>" + cell(esc(p.name)) + cell(num(p.nominal) + u, true) +
         cell(num(p.value) + " &#177; " + num(p.sigma, 2) + u +
                  (p.at_bound ? " <span class=\"bound\">at bound</span>" : ""), true) +
         cell("[" + num(p.ci_lo) + ", " + num(p.ci_hi) + "]", true) + cell("[" + num(p.lower) + ", " + num(p.upper) + "]", true) +
         "</tr>";
  }
  return h + "</table>";
}

std::string gapsTable(const std::vector<ChannelGap>& gaps) {
  std::string h = "<table>" + headRow({"channel", "unit", "RMSE before", "RMSE after", "NRMSE before", "NRMSE after",
                                       "fit % before", "fit % after", "noise floor", "gap closed %"});
  for (const ChannelGap& g : gaps)
    h += "<tr>" + cell(esc(g.channel.name())) + cell(esc(g.channel.unit())) + cell(num(g.before.rmse), true) +
         cell(num(g.after.rmse), true) + cell(num(g.before.nrmse), true) + cell(num(g.after.nrmse), true) +
         cell(num(g.before.fit_pct), true) + cell(num(g.after.fit_pct), true) + cell(num(g.before.noise_floor), true) +
         cell(num(g.closed_pct, 3), true) + "</tr>\n";
  return h + "</table>\n";
}

std::string rankingSection(const DiagnosisResult& r) {
  std::string h = "<h2 id=\"which\">Which effect: candidates ranked on held-out data</h2>\n";
  if (r.ranked.empty()) return h + "<p>No candidate was fitted.</p>\n";
  h += waterfall(r) + "<table class=\"rank\">\n" +
       headRow({"#", "candidate", "verdict and reason", "gap closed, all channels %", "dominant-channel reduction %", "BIC",
                "training cost before &#8594; after", "parameters (correlated pairs below)"});
  for (std::size_t i = 0; i < r.ranked.size(); ++i) {
    const CandidateResult& c = r.ranked[i];
    const std::string per_channel = c.heldout.empty() ? "" : "<details><summary>held-out, per channel</summary>" +
                                                                 gapsTable(c.heldout) + "</details>";
    const std::string correlated = c.correlated.empty() ? "" : "<br/><span class=\"small\">correlated: " +
                                                                   esc(joined(c.correlated, "; ")) + "</span>";
    h += "<tr>" + cell(std::to_string(i + 1), true) +
         cell("<b>" + esc(c.name) + "</b><br/><span class=\"small\">" + esc(c.description) + "</span>" + per_channel) +
         cell(badge(c.verdict) + "<br/><span class=\"small\">" + esc(c.reason) + "</span>") +
         cell(num(c.heldout_closed_pct, 3), true) + cell(num(c.heldout_reduction_pct, 3), true) + cell(num(c.bic, 6), true) +
         cell(num(c.train_cost_before) + " &#8594; " + num(c.train_cost_after), true) + cell(paramsTable(c) + correlated) +
         "</tr>\n";
  }
  return h + "</table>\n";
}

std::string combinationSection(const DiagnosisResult& r) {
  std::string h = "<h2 id=\"howfar\">How far it shrinks: the combination on held-out data</h2>\n";
  h += r.combination.empty() ? "<p>No combination of candidates was selected.</p>\n"
                             : "<p>Forward-stepwise selection: <b>" + esc(joined(r.combination, " + ")) + "</b></p>\n";
  if (r.combined.empty()) return h;
  h += gapsTable(r.combined);
  // NRMSE is dimensionless, so every channel fits on one axis; the dash is the noise floor in
  // the same normalisation (noise / std(measured) = noise nrmse / rmse).
  Chart c("Normalised RMSE per channel before and after", "", "NRMSE [1]", kWide, 260);
  std::vector<std::string> names;
  std::vector<double> values;
  for (const ChannelGap& g : r.combined)
    names.push_back(g.channel.name()), values.push_back(g.before.nrmse), values.push_back(g.after.nrmse);
  c.xCategories(names);
  c.yFit(values, true);
  for (std::size_t i = 0; i < r.combined.size(); ++i) {
    const ChannelGap& g = r.combined[i];
    const double x = static_cast<double>(i);
    if (std::isfinite(g.before.nrmse))
      c.bar(x + 0.12, x + 0.48, 0.0, g.before.nrmse, kNominal, "bar", g.channel.name() + " before: " + num(g.before.nrmse));
    if (std::isfinite(g.after.nrmse))
      c.bar(x + 0.52, x + 0.88, 0.0, g.after.nrmse, kAugmented, "bar", g.channel.name() + " after: " + num(g.after.nrmse));
    const double floor = g.before.rmse > 0.0 ? g.before.noise_floor * g.before.nrmse / g.before.rmse
                                             : std::numeric_limits<double>::quiet_NaN();
    if (std::isfinite(floor)) c.hline(x + 0.05, x + 0.95, floor, "#222222", true);
  }
  c.legend("nominal", kNominal);
  c.legend("with the combination", kAugmented);
  c.legend("noise floor", "#222222");
  return h + c.svg();
}

PlotLine difference(const Overlay& o, const std::vector<double>& model) {
  PlotLine d;
  const std::size_t n = std::min({o.t_s.size(), o.measured.size(), model.size()});
  for (std::size_t i = 0; i < n; ++i) d.x.push_back(o.t_s[i]), d.y.push_back(o.measured[i] - model[i]);
  return d;
}

std::string overlaySection(const DiagnosisResult& r) {
  if (r.overlays.empty()) return "";
  std::string h = "<h2 id=\"overlays\">Overlays and residuals on held-out data</h2>\n"
                  "<p class=\"small\">Shaded: the worst windows of the channel. Lines keep every pixel column's "
                  "minimum and maximum, so spikes stay visible.</p>\n";
  const std::size_t columns = kMaxPointsPerLine / 2;
  for (const Overlay& o : r.overlays) {
    double t0 = std::numeric_limits<double>::infinity(), t1 = -t0;
    for (const double t : o.t_s)
      if (std::isfinite(t)) t0 = std::min(t0, t), t1 = std::max(t1, t);
    if (!(t1 > t0)) continue;
    const auto decimated = [&](const PlotLine& l) { return decimateMinMax(l.x, l.y, t0, t1, columns); };
    struct Drawn { PlotLine line; std::string name; const char* colour; };
    std::vector<Drawn> signals, residuals;
    if (!o.measured.empty()) signals.push_back({decimated({o.t_s, o.measured}), "measured", kMeasured});
    if (!o.nominal.empty()) {
      signals.push_back({decimated({o.t_s, o.nominal}), "nominal", kNominal});
      residuals.push_back({decimated(difference(o, o.nominal)), "measured - nominal", kNominal});
    }
    if (!o.augmented.empty()) {
      signals.push_back({decimated({o.t_s, o.augmented}), "augmented", kAugmented});
      residuals.push_back({decimated(difference(o, o.augmented)), "measured - augmented", kAugmented});
    }
    h += "<h3>" + esc(o.log) + ": " + esc(withUnit(o.channel.name(), o.channel.unit())) + "</h3>\n";
    for (const bool residual : {false, true}) {
      const std::vector<Drawn>& lines = residual ? residuals : signals;
      if (lines.empty()) continue;
      Chart c(residual ? "residual " + o.channel.name() : o.channel.name(), "t [s]",
              withUnit(residual ? "residual" : o.channel.name(), o.channel.unit()),
              kWide, residual ? 190 : 240);
      std::vector<double> all;
      for (const Drawn& d : lines) all.insert(all.end(), d.line.y.begin(), d.line.y.end());
      c.xNumeric(t0, t1);
      c.yFit(all, residual);
      if (residual) {
        for (const SliceGap& w : r.worst_windows)
          if (w.channel == o.channel && w.t1_s > t0 && w.t0_s < t1)
            c.span(w.t0_s, w.t1_s, kWorst, w.label + ": RMSE " + num(w.rmse) + " " + o.channel.unit());
        c.hline(c.xLo(), c.xHi(), 0.0, "#888888", false);
        c.legend("worst window", kWorst);
      }
      for (const Drawn& d : lines) {
        c.line(d.line, d.colour);
        c.legend(d.name, d.colour);
      }
      h += c.svg();
    }
  }
  return h;
}

std::string worstTable(const DiagnosisResult& r) {
  if (r.worst_windows.empty()) return "";
  std::string h = "<h3>Worst windows</h3>\n<table>" + headRow({"window", "channel", "from [s]", "to [s]", "RMSE", "n"});
  for (const SliceGap& w : r.worst_windows)
    h += "<tr>" + cell(esc(w.label)) + cell(esc(w.channel.name())) + cell(num(w.t0_s, 6), true) + cell(num(w.t1_s, 6), true) +
         cell(num(w.rmse) + " " + esc(w.channel.unit()), true) + cell(std::to_string(w.n), true) + "</tr>\n";
  return h + "</table>\n";
}

// One small bar chart per channel of the slices (regimes or bands), in order of appearance;
// the dashed line is the channel's noise floor.
std::string sliceCharts(const DiagnosisResult& r, const std::vector<SliceGap>& slices, const std::string& what,
                        const char* n_name) {
  std::vector<Channel> channels;
  for (const SliceGap& s : slices)
    if (std::find(channels.begin(), channels.end(), s.channel) == channels.end()) channels.push_back(s.channel);
  std::string h = "<div class=\"charts\">\n";
  for (const Channel& ch : channels) {
    std::vector<const SliceGap*> mine;
    std::vector<std::string> labels;
    std::vector<double> values;
    for (const SliceGap& s : slices)
      if (s.channel == ch) mine.push_back(&s), labels.push_back(s.label), values.push_back(s.rmse);
    const std::string unit = ch.unit();
    const double noise = noiseOf(r, ch);
    values.push_back(noise);
    Chart c(what + ": " + ch.name(), "", withUnit("RMSE", unit), kNarrow, 230);
    c.xCategories(labels);
    c.yFit(values, true);
    for (std::size_t i = 0; i < mine.size(); ++i) {
      const double x = static_cast<double>(i), v = mine[i]->rmse;
      if (!std::isfinite(v)) continue;
      c.bar(x + 0.2, x + 0.8, 0.0, v, kSliceBar, "bar",
            mine[i]->label + ": " + num(v) + " " + unit + " (" + std::to_string(mine[i]->n) + " " + n_name + ")");
      c.label(x + 0.5, v, -4, num(v, 3));
    }
    if (std::isfinite(noise)) {
      c.hline(c.xLo(), c.xHi(), noise, "#222222", true);
      c.legend("noise floor", "#222222");
    }
    h += c.svg();
  }
  return h + "</div>\n";
}

}  // namespace

std::string diagnosisHtml(const DiagnosisResult& r) {
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n<title>Rotorbench diagnosis: " +
                  esc(r.vehicle) + "</title>\n" + kCss + "</head>\n<body>\n";
  h += "<h1>Sim-to-real diagnosis: " + esc(r.vehicle) + "</h1>\n";
  h += metaTable(r) + answerSection(r) + nominalSection(r) + rankingSection(r) + combinationSection(r);
  h += overlaySection(r) + worstTable(r);
  if (!r.by_regime.empty())
    h += "<h2 id=\"regimes\">Gap by flight regime (nominal model)</h2>\n" + sliceCharts(r, r.by_regime, "by regime", "samples");
  if (!r.by_band.empty())
    h += "<h2 id=\"bands\">Residual by frequency band (nominal model)</h2>\n" + sliceCharts(r, r.by_band, "by band", "bins");
  return h + "<p class=\"small\">Rotorbench diagnosis report, schema rotorbench-diagnosis/1.</p>\n</body>\n</html>\n";
}

void writeReport(const DiagnosisResult& r, const std::string& html_path, const std::string& json_path) {
  if (!html_path.empty()) writeFileAtomically(html_path, diagnosisHtml(r));
  if (!json_path.empty()) writeFileAtomically(json_path, diagnosisJson(r));
}

std::vector<std::string> rankedCandidatesText(const std::vector<CandidateResult>& ranked, const std::string& indent) {
  std::vector<std::string> lines;
  char b[256];  // the fixed-width columns; names, reasons and units are appended
  for (const CandidateResult& c : ranked) {
    const std::string closed =
        std::isfinite(c.heldout_closed_pct) ? std::to_string(std::lround(c.heldout_closed_pct)) + "%" : "-";
    std::snprintf(b, sizeof b, "%-16s %-17s %5s  %+7.1f %%  ", c.name.c_str(), toString(c.verdict), closed.c_str(),
                  -c.heldout_reduction_pct);
    lines.push_back(indent + b + c.reason);  // the reason appended, so no length cuts it
    for (const ParamEstimate& p : c.params) {
      std::snprintf(b, sizeof b, "    %-16s %12.5g  (95 %% CI %.4g .. %.4g, nominal %.4g) ", p.name.c_str(), p.value,
                    p.ci_lo, p.ci_hi, p.nominal);
      lines.push_back(indent + b + p.unit + (p.at_bound ? "  AT BOUND" : ""));
    }
    for (const std::string& k : c.correlated) lines.push_back(indent + "    correlated: " + k);
  }
  return lines;
}

}  // namespace rb::diag
