// Time-series plot widget on ImDrawList: ring buffers, min/max decimation, one pane widget.
// This file: the buffers, the decimation and timePlot with its layout, input and view stages;
// the drawing stages are in plot_draw.cpp.
#include "plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <unordered_map>

#include <imgui_internal.h>

#include "plot_internal.hpp"

namespace rbui {

// ------------------------------------------------------------------------------------------------
// SeriesBuffer

SeriesBuffer::SeriesBuffer(std::size_t capacity)
    : t_(std::max<std::size_t>(capacity, 1)), v_(std::max<std::size_t>(capacity, 1)) {}

void SeriesBuffer::push(double t, float v) {
  if (!(t == t)) return;                       // NaN time
  if (size_ > 0 && !(t > tBack())) return;     // keep t strictly increasing
  const std::size_t cap = t_.size();
  if (size_ < cap) {
    const std::size_t p = phys(size_);
    t_[p] = t;
    v_[p] = v;
    ++size_;
  } else {  // full: overwrite the oldest slot, which becomes the newest
    t_[head_] = t;
    v_[head_] = v;
    head_ = head_ + 1 == cap ? 0 : head_ + 1;
  }
}

void SeriesBuffer::clear() {
  head_ = 0;
  size_ = 0;
}

std::size_t SeriesBuffer::lowerBound(double t0) const {
  std::size_t lo = 0, n = size_;  // search [lo, lo + n)
  while (n > 0) {
    const std::size_t half = n / 2;
    const std::size_t mid = lo + half;
    if (t(mid) < t0) {
      lo = mid + 1;
      n -= half + 1;
    } else {
      n = half;
    }
  }
  return lo;
}

std::size_t SeriesBuffer::nearest(double t0) const {
  if (size_ == 0) return 0;
  const std::size_t i = lowerBound(t0);
  if (i == 0) return 0;
  if (i == size_) return size_ - 1;
  return (t0 - t(i - 1) <= t(i) - t0) ? i - 1 : i;
}

// ------------------------------------------------------------------------------------------------
// Decimation

std::size_t decimateMinMax(const SeriesBuffer& s, double t0, double t1, int columns, float* mins,
                           float* maxs, unsigned char* has) {
  if (columns <= 0) return 0;
  std::fill(has, has + columns, static_cast<unsigned char>(0));
  if (!(t1 > t0) || s.size() == 0) return 0;

  const std::size_t n = s.size();
  const std::size_t cap = s.capacity();
  const double* T = s.rawT();
  const float* V = s.rawV();
  std::size_t i = s.lowerBound(t0);
  if (i == n) return 0;
  std::size_t p = s.phys(i);
  std::size_t visited = 0;
  const double inv_w = static_cast<double>(columns) / (t1 - t0);
  const int last = columns - 1;

  double t = T[p];
  while (t < t1) {
    // Column of t: estimate, then correct so that the bins are exactly those of columnStart().
    double kf = (t - t0) * inv_w;
    int k = kf >= static_cast<double>(last) ? last : static_cast<int>(kf);
    if (k < 0) k = 0;
    while (k < last && t >= columnStart(t0, t1, columns, k + 1)) ++k;
    while (k > 0 && t < columnStart(t0, t1, columns, k)) --k;
    const double edge = k < last ? columnStart(t0, t1, columns, k + 1) : t1;

    float mn = std::numeric_limits<float>::infinity();
    float mx = -std::numeric_limits<float>::infinity();
    bool done = false;
    do {  // all samples of column k (t < edge holds for the first one by construction)
      const float v = V[p];
      if (std::isfinite(v)) {
        mn = v < mn ? v : mn;
        mx = v > mx ? v : mx;
      }
      ++visited;
      ++i;
      if (i == n) {
        done = true;
        break;
      }
      ++p;
      if (p == cap) p = 0;
      t = T[p];
    } while (t < edge);
    if (mn <= mx) {
      mins[k] = mn;
      maxs[k] = mx;
      has[k] = 1;
    }
    if (done) break;
  }
  return visited;
}

double niceTickStep(double range, double target_ticks) {
  if (!(range > 0.0) || !(target_ticks > 0.0) || !std::isfinite(range)) return 1.0;
  const double raw = range / target_ticks;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double nice = norm < 1.5 ? 1.0 : norm < 3.5 ? 2.0 : norm < 7.5 ? 5.0 : 10.0;
  return nice * mag;
}

// ------------------------------------------------------------------------------------------------
// Widget

using detail::cursorTooltip;
using detail::drawCursor;
using detail::drawLegend;
using detail::drawPaneBackground;
using detail::drawPausedNote;
using detail::drawTimeAxis;
using detail::drawTraces;
using detail::drawValueAxis;
using detail::PaneColors;
using detail::paneColors;
using detail::PaneInput;
using detail::PaneLayout;
using detail::PlotCursor;
using detail::PlotMap;
using detail::Scratch;

namespace {

std::unordered_map<ImGuiID, Scratch>& scratchPool() {
  static std::unordered_map<ImGuiID, Scratch> pool;
  return pool;
}

template <class T>
void growTo(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);  // grows only; never shrinks, so no per-frame allocation
}

// ---- timePlot stages ------------------------------------------------------------------------
// timePlot runs these in order each frame: lay out the pane, hit-test the legend, update the
// time window from the mouse, decimate, fit the y range, then draw back to front (background,
// axes, traces, cursor, border, legend, paused note) and finally the cursor tooltip.

/// Time span covered by the data of all series.
struct DataExtent {
  double newest = -std::numeric_limits<double>::infinity();
  double oldest = std::numeric_limits<double>::infinity();
  bool any_data = false;
};

/// Item rect of a pane: ImGui's CalcItemSize rules, with a minimum size that keeps room for the
/// tick labels and a legend row.
ImRect paneRect(const ImGuiWindow* window, const ImVec2& size) {
  ImVec2 sz = ImGui::CalcItemSize(size, ImGui::GetContentRegionAvail().x, 200.0f);
  sz.x = std::max(sz.x, 160.0f);
  sz.y = std::max(sz.y, 90.0f);
  const ImVec2 origin = window->DC.CursorPos;
  return ImRect(origin, ImVec2(origin.x + sz.x, origin.y + sz.y));
}

/// Plot area inside the item (y tick labels on the left, time tick labels below) and the number
/// of min/max columns across it.
PaneLayout paneLayout(const ImRect& bb, const PlotView& view) {
  PaneLayout L;
  L.bb = bb;
  L.th = ImGui::GetTextLineHeight();
  const float label_w = ImGui::CalcTextSize("-0000.00").x;
  L.pr = ImRect(ImVec2(bb.Min.x + label_w + 6.0f, bb.Min.y + 1.0f), ImVec2(bb.Max.x - 2.0f, bb.Max.y - L.th - 3.0f));
  L.pw = std::max(L.pr.GetWidth(), 1.0f);
  L.ph = std::max(L.pr.GetHeight(), 1.0f);
  // One min/max column per `column_px` pixels (PlotView): 1 is exact; 2 halves the line
  // vertices, which a software rasteriser (Mesa llvmpipe) pays for per covered tile.
  L.colw = std::max(1.0f, view.column_px);
  L.cols = std::max(1, static_cast<int>(L.pw / L.colw));
  L.sw = std::floor(L.th * 0.75f);  // swatch
  return L;
}

/// Legend entry rects, wrapped into rows along the top of the plot area. Laid out before any
/// interaction because a press is hit-tested against them.
void layoutLegend(Scratch& st, const PaneLayout& L, const PlotSeries* series, int n_series) {
  growTo(st.legend, static_cast<std::size_t>(n_series));
  float x = L.pr.Min.x + 6.0f, y = L.pr.Min.y + 3.0f;
  for (int s = 0; s < n_series; ++s) {
    const char* lab = series[s].label ? series[s].label : "";
    const float w = L.sw + 4.0f + ImGui::CalcTextSize(lab, ImGui::FindRenderedTextEnd(lab)).x;
    if (s > 0 && x + w > L.pr.Max.x - 6.0f) {
      x = L.pr.Min.x + 6.0f;
      y += L.th + 2.0f;
    }
    st.legend[s] = ImRect(ImVec2(x - 2.0f, y - 1.0f), ImVec2(x + w + 2.0f, y + L.th + 1.0f));
    x += w + 12.0f;
  }
}

/// Legend entry under the mouse (the last one that contains it), -1 if none or not hovered.
int legendHit(const Scratch& st, const PaneInput& in, int n_series) {
  int hit = -1;
  if (in.hovered || in.held)
    for (int s = 0; s < n_series; ++s)
      if (st.legend[s].Contains(in.mouse)) hit = s;
  return hit;
}

/// Oldest and newest sample time over all series that have data.
DataExtent dataExtent(const PlotSeries* series, int n_series) {
  DataExtent e;
  for (int s = 0; s < n_series; ++s) {
    const SeriesBuffer* d = series[s].data;
    if (!d || d->empty()) continue;
    e.newest = std::max(e.newest, d->tBack());
    e.oldest = std::min(e.oldest, d->tFront());
  }
  e.any_data = e.newest > -std::numeric_limits<double>::infinity();
  return e;
}

/// Repairs a non-finite or out-of-range span / right edge and, while following, moves the right
/// edge to the data: the newest sample at the right edge, or, until a span of data exists, the
/// first sample at the left edge (no empty negative-time axis at the start of a run).
void followData(PlotView* view, const DataExtent& ext) {
  if (!(view->span_s == view->span_s)) view->span_s = 10.0;
  view->span_s = std::clamp(view->span_s, kPlotMinSpan, kPlotMaxSpan);
  if (!std::isfinite(view->t_end)) view->t_end = 0.0;
  if (view->follow) view->t_end = ext.any_data ? std::max(ext.newest, ext.oldest + view->span_s) : view->t_end;
}

/// Mouse interaction with the time axis: press bookkeeping, double-click back to follow mode,
/// left-drag pan, wheel zoom about the mouse, legend click toggles; finally keeps a paused view
/// on the data.
void handleMouse(Scratch& st, const PaneInput& in, const PaneLayout& L, const DataExtent& ext, PlotSeries* series,
                 int n_series, PlotView* view) {
  const ImGuiIO& io = ImGui::GetIO();
  const ImVec2 mouse = in.mouse;
  if (in.held && io.MouseClicked[0]) {  // press started on this widget this frame
    st.press_legend = in.legend_hover;
    st.panning = in.legend_hover < 0;
    st.dragging = false;
    st.press_x = mouse.x;
    st.press_t_end = view->t_end;
  }
  if (in.hovered && io.MouseDoubleClicked[0] && in.legend_hover < 0) {
    view->follow = true;
    st.panning = false;
    if (ext.any_data) view->t_end = ext.newest;
  }
  if (in.held && st.panning) {  // pan: the time under the mouse stays under the mouse
    const float thr = io.MouseDragThreshold;
    if (!st.dragging && io.MouseDragMaxDistanceSqr[0] >= thr * thr) st.dragging = true;
    if (st.dragging && std::isfinite(mouse.x)) {
      view->follow = false;
      view->t_end = st.press_t_end - static_cast<double>(mouse.x - st.press_x) * view->span_s / L.pw;
    }
  }
  if (in.hovered && io.MouseWheel != 0.0f) {  // zoom about the time under the mouse
    const double span = view->span_s;
    const double frac = std::clamp((mouse.x - L.pr.Min.x) / L.pw, 0.0f, 1.0f);
    const double tc = view->t_end - span + frac * span;
    const double new_span =
        std::clamp(span * std::pow(0.8, static_cast<double>(io.MouseWheel)), kPlotMinSpan, kPlotMaxSpan);
    view->span_s = new_span;
    view->t_end = tc + (1.0 - frac) * new_span;
    view->follow = false;
    st.press_x = mouse.x;  // re-anchor a pan in progress
    st.press_t_end = view->t_end;
  }
  if (in.released_on_item && st.press_legend >= 0 && st.press_legend == in.legend_hover && st.press_legend < n_series)
    series[st.press_legend].visible = !series[st.press_legend].visible;
  if (!in.held && !io.MouseDown[0]) {
    st.press_legend = -1;
    st.panning = false;
    st.dragging = false;
  }
  if (!view->follow && ext.any_data)
    view->t_end = std::clamp(view->t_end, ext.oldest, ext.newest + 0.5 * view->span_s);
}

/// The visible time window from the (now settled) view; the y range is filled in by fitYRange.
PlotMap timeWindow(const PlotView& view, const PaneLayout& L) {
  PlotMap m;
  m.span = view.span_s;
  m.t1 = view.t_end;
  m.t0 = m.t1 - m.span;
  // Half-open bins [t0, t1e): nudge the end so that the newest sample (at t1 while following)
  // is inside the last column.
  m.t1e = std::nextafter(m.t1, std::numeric_limits<double>::infinity());
  m.x_per_s = static_cast<float>(L.pw / m.span);
  m.pr = L.pr;
  m.ph = L.ph;
  return m;
}

/// Min/max per column of every visible series into the scratch arrays (hidden series get empty
/// columns). Returns the value range over all of them in *lo, *hi (lo > hi: nothing visible),
/// which the auto y range uses.
void decimateSeries(Scratch& st, const PaneLayout& L, const PlotMap& m, const PlotSeries* series, int n_series,
                    double* lo_out, double* hi_out) {
  const int cols = L.cols;
  const std::size_t need = static_cast<std::size_t>(cols) * static_cast<std::size_t>(n_series);
  growTo(st.mins, need);
  growTo(st.maxs, need);
  growTo(st.has, need);
  growTo(st.pts, static_cast<std::size_t>(2 * cols + 4));
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int s = 0; s < n_series; ++s) {
    const PlotSeries& ps = series[s];
    unsigned char* has = st.has.data() + static_cast<std::size_t>(s) * cols;
    if (!ps.visible || !ps.data) {
      std::fill(has, has + cols, static_cast<unsigned char>(0));
      continue;
    }
    float* mn = st.mins.data() + static_cast<std::size_t>(s) * cols;
    float* mx = st.maxs.data() + static_cast<std::size_t>(s) * cols;
    decimateMinMax(*ps.data, m.t0, m.t1e, cols, mn, mx, has);
    for (int k = 0; k < cols; ++k)
      if (has[k]) {
        lo = std::min(lo, static_cast<double>(mn[k]));
        hi = std::max(hi, static_cast<double>(mx[k]));
      }
  }
  *lo_out = lo;
  *hi_out = hi;
}

/// y range: with auto y the data range plus 5 % each side (never zero height; written back to
/// the view), else the view's own range after repairing it.
void fitYRange(PlotView* view, double lo, double hi, PlotMap* m) {
  double ylo, yhi;
  if (view->auto_y && lo <= hi) {
    double r = hi - lo;
    if (!(r > 1e-12 * std::max(1.0, std::fabs(hi)))) {  // constant: never zero height
      const double c = 0.5 * (lo + hi);
      const double pad = c != 0.0 ? 0.1 * std::fabs(c) : 1.0;
      lo = c - pad;
      hi = c + pad;
      r = hi - lo;
    }
    ylo = lo - 0.05 * r;
    yhi = hi + 0.05 * r;
    view->y_min = static_cast<float>(ylo);
    view->y_max = static_cast<float>(yhi);
  } else {
    if (!std::isfinite(view->y_min)) view->y_min = -1.0f;
    if (!std::isfinite(view->y_max) || !(view->y_max > view->y_min)) view->y_max = view->y_min + 1.0f;
    ylo = view->y_min;
    yhi = view->y_max;
  }
  m->ylo = ylo;
  m->yhi = yhi;
  m->yr = yhi - ylo;
}

}  // namespace

void releasePlotScratch() {
  std::unordered_map<ImGuiID, Scratch>().swap(scratchPool());
}

bool timePlot(const char* id, const ImVec2& size, PlotSeries* series, int n_series,
              PlotView* view, const char* unit) {
  ImGuiWindow* window = ImGui::GetCurrentWindow();
  if (window->SkipItems) return false;
  if (n_series < 0) n_series = 0;
  const ImGuiID gid = window->GetID(id);

  // Item and mouse state.
  const ImRect bb = paneRect(window, size);
  ImGui::ItemSize(bb);
  if (!ImGui::ItemAdd(bb, gid)) return false;  // clipped: no cost
  PaneInput in;
  in.released_on_item = ImGui::ButtonBehavior(bb, gid, &in.hovered, &in.held);
  if (in.hovered) ImGui::SetItemUsingMouseWheel();
  Scratch& st = scratchPool()[gid];  // inserts once per widget id
  const PaneLayout L = paneLayout(bb, *view);
  layoutLegend(st, L, series, n_series);
  in.mouse = ImGui::GetIO().MousePos;
  in.legend_hover = legendHit(st, in, n_series);

  // Time window, data, y range.
  const DataExtent ext = dataExtent(series, n_series);
  followData(view, ext);
  handleMouse(st, in, L, ext, series, n_series, view);
  PlotMap m = timeWindow(*view, L);
  double lo = 0.0, hi = 0.0;
  decimateSeries(st, L, m, series, n_series, &lo, &hi);
  fitYRange(view, lo, hi, &m);

  // Drawing, back to front.
  ImDrawList* dl = window->DrawList;
  const PaneColors c = paneColors();
  drawPaneBackground(dl, L.pr, c);
  drawTimeAxis(dl, L, m, c);
  drawValueAxis(dl, L, m, c, unit);
  dl->PushClipRect(L.pr.Min, L.pr.Max, true);
  drawTraces(dl, st, L, m, series, n_series);
  const PlotCursor cur = drawCursor(dl, in, L, m, series, n_series, c);
  dl->PopClipRect();
  dl->AddRect(L.pr.Min, L.pr.Max, c.border, ImGui::GetStyle().FrameRounding);
  drawLegend(dl, st, L, in.legend_hover, series, n_series, c);
  if (!view->follow) drawPausedNote(dl, L.pr, c);
  if (cur.on) cursorTooltip(series, n_series, m, L, cur.tc, unit);
  return in.hovered;
}

bool plotViewControls(const char* id, PlotView* view) {
  ImGui::PushID(id);
  bool changed = false;
  float span = static_cast<float>(view->span_s);
  ImGui::SetNextItemWidth(ImGui::GetFontSize() * 10.0f);
  if (ImGui::SliderFloat("span", &span, 1.0f, 60.0f, "%.1f s", ImGuiSliderFlags_Logarithmic)) {
    view->span_s = std::clamp(static_cast<double>(span), 1.0, kPlotMaxSpan);
    changed = true;
  }
  ImGui::SameLine();
  if (ImGui::Button(view->follow ? "Pause" : "Follow")) {
    view->follow = !view->follow;
    changed = true;
  }
  ImGui::SameLine();
  changed |= ImGui::Checkbox("auto y", &view->auto_y);
  ImGui::PopID();
  return changed;
}

}  // namespace rbui
