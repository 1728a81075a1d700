// Time-series plot widget, drawing (plot.hpp): the pane background, the time and value axes
// with their ticks, the traces from the min/max columns (solid or dashed, through the GL line
// path when it is up), the cursor, the legend, the paused note and the cursor tooltip.
#include <cmath>
#include <cstdio>
#include <limits>

#include "gl_lines.hpp"
#include "plot_internal.hpp"

namespace rbui::detail {
namespace {

ImVec2 lerp2(const ImVec2& a, const ImVec2& b, float f) {
  return ImVec2(a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f);
}

/// Moves `far` along the segment near->far so that its x does not pass `xlim` (keeps line
/// directions exact while avoiding huge coordinates for far-away neighbour samples).
void clipEndX(ImVec2& far, const ImVec2& near, float xlim, bool left) {
  const bool beyond = left ? far.x < xlim : far.x > xlim;
  if (!beyond || far.x == near.x) return;
  const float f = (xlim - near.x) / (far.x - near.x);
  far = lerp2(near, far, f);
}

void strokeDashed(ImDrawList* dl, const ImVec2* pts, int n, ImU32 col, float thickness,
                  float min_period, int max_dashes) {
  if (n < 2) return;
  float total = 0.f;
  for (int i = 1; i < n; ++i) {
    const float dx = pts[i].x - pts[i - 1].x, dy = pts[i].y - pts[i - 1].y;
    total += std::sqrt(dx * dx + dy * dy);
  }
  // Bound the number of dashes (and so the vertex count) for long, noisy paths.
  const float period = std::max(min_period, total / static_cast<float>(std::max(max_dashes, 1)));
  const float on_len = 0.6f * period, off_len = period - on_len;
  // The dashes as independent segments (point pairs): one GL draw when the GL line path is up,
  // else stroked with ImDrawList. Grows only when a longer path appears.
  static std::vector<ImVec2> seg;
  seg.clear();
  bool on = true;
  float remaining = on_len;
  ImVec2 last = pts[0];
  for (int i = 1; i < n; ++i) {
    const ImVec2 a = pts[i - 1], b = pts[i];
    const float dx = b.x - a.x, dy = b.y - a.y;
    const float len = std::sqrt(dx * dx + dy * dy);
    float pos = 0.f;
    while (len - pos > remaining) {
      pos += remaining;
      const ImVec2 q = lerp2(a, b, pos / len);
      if (on) {
        seg.push_back(last);
        seg.push_back(q);
      }
      last = q;
      on = !on;
      remaining = on ? on_len : off_len;
    }
    remaining -= len - pos;
    if (on) {
      seg.push_back(last);
      seg.push_back(b);
    }
    last = b;
  }
  if (seg.empty()) return;
  const ImVec4 clip(dl->GetClipRectMin().x, dl->GetClipRectMin().y, dl->GetClipRectMax().x, dl->GetClipRectMax().y);
  if (glLinesAdd(dl, seg.data(), static_cast<int>(seg.size()), col, clip, true)) return;
  for (std::size_t k = 0; k + 1 < seg.size(); k += 2) dl->AddLine(seg[k], seg[k + 1], col, thickness);
}

int decimalsForStep(double step) {
  const int d = static_cast<int>(-std::floor(std::log10(step) + 1e-9));
  return std::clamp(d, 0, 9);
}

void formatTick(char* buf, std::size_t n, double v, double step) {
  if (std::fabs(v) < step * 1e-6) v = 0.0;  // no "-0.00"
  const int d = decimalsForStep(step);
  if (std::fabs(v) >= 1e6 || d > 6)
    std::snprintf(buf, n, "%.3g", v);
  else
    std::snprintf(buf, n, "%.*f", d, v);
}

ImU32 withAlpha(ImU32 c, float a) {
  ImVec4 v = ImGui::ColorConvertU32ToFloat4(c);
  v.w *= a;
  return ImGui::ColorConvertFloat4ToU32(v);
}

// The opaque colour that blending `top` over the panel background gives. The panel background is
// opaque WindowBg (or the framebuffer clear of the same colour while panels tile), so this is
// exactly what the blended fill would show.
ImU32 overWindowBg(ImU32 top) {
  const ImVec4 t = ImGui::ColorConvertU32ToFloat4(top), b = ImGui::GetStyleColorVec4(ImGuiCol_WindowBg);
  const float a = t.w;
  return ImGui::ColorConvertFloat4ToU32(
      ImVec4(t.x * a + b.x * (1 - a), t.y * a + b.y * (1 - a), t.z * a + b.z * (1 - a), 1.0f));
}

/// Semi-transparent plate behind text drawn over the traces (legend entries, paused note).
void drawLabelPlate(ImDrawList* dl, const ImVec2& min, const ImVec2& max, const PaneColors& c) {
  dl->AddRectFilled(min, max, withAlpha(c.bg, 0.85f), ImGui::GetStyle().FrameRounding);
}

/// Polyline of series s from its min/max columns into pts (capacity 2 * cols + 4): the sample
/// just before the window, one or two vertices per column, the sample just after the window.
/// Returns the vertex count; *first_in is 1 if pts[0] is the sample before the window, else 0.
int buildTrace(const Scratch& st, int s, const PaneLayout& L, const PlotMap& m, const SeriesBuffer& d, ImVec2* pts,
               int* first_in) {
  const int cols = L.cols;
  const std::size_t off = static_cast<std::size_t>(s) * cols;
  const float* mn = st.mins.data() + off;
  const float* mx = st.maxs.data() + off;
  const unsigned char* has = st.has.data() + off;
  int n = 0;
  const std::size_t i0 = d.lowerBound(m.t0);
  if (i0 > 0 && std::isfinite(d.v(i0 - 1))) pts[n++] = ImVec2(m.X(d.t(i0 - 1)), m.Y(d.v(i0 - 1)));
  *first_in = n;
  float prev_y = n ? pts[0].y : 0.0f;
  for (int k = 0; k < cols; ++k) {
    if (!has[k]) continue;
    const float x = L.pr.Min.x + (static_cast<float>(k) + 0.5f) * L.colw;
    const float ya = m.Y(mn[k]), yb = m.Y(mx[k]);  // ya >= yb on screen
    if (ya - yb < 1.0f) {
      // Min and max within a pixel: one point. A point that continues a horizontal run
      // (within a quarter pixel) moves the run's end instead of adding a vertex: a software
      // rasteriser pays per triangle, and flat traces are common (hover, rates at rest).
      const float y = 0.5f * (ya + yb);
      if (n >= 2 && std::fabs(pts[n - 1].y - y) < 0.25f && std::fabs(pts[n - 2].y - y) < 0.25f)
        pts[n - 1].x = x;
      else
        pts[n++] = ImVec2(x, y);
    } else if (n == 0 || prev_y >= 0.5f * (ya + yb)) {  // coming from below
      pts[n++] = ImVec2(x, ya);
      pts[n++] = ImVec2(x, yb);
    } else {
      pts[n++] = ImVec2(x, yb);
      pts[n++] = ImVec2(x, ya);
    }
    prev_y = pts[n - 1].y;
  }
  const std::size_t i1 = d.lowerBound(m.t1e);
  if (i1 < d.size() && std::isfinite(d.v(i1))) pts[n++] = ImVec2(m.X(d.t(i1)), m.Y(d.v(i1)));
  return n;
}

/// Strokes one trace: the outside neighbours are pulled in to two plot widths beyond the area,
/// then dashed (setpoints) or solid via the GL line path, ImDrawList without it; a single point
/// becomes a dot.
void strokeTrace(ImDrawList* dl, const PlotSeries& ps, ImVec2* pts, int n, int first_in, const PaneLayout& L) {
  if (n >= 2) {
    if (first_in == 1) clipEndX(pts[0], pts[1], L.pr.Min.x - 2.0f * L.pw, true);
    clipEndX(pts[n - 1], pts[n - 2], L.pr.Max.x + 2.0f * L.pw, false);
    if (ps.dashed)
      strokeDashed(dl, pts, n, ps.color, 2.0f, 10.0f, L.cols);
    else if (!glLinesAdd(dl, pts, n, ps.color,
                         ImVec4(dl->GetClipRectMin().x, dl->GetClipRectMin().y, dl->GetClipRectMax().x,
                                dl->GetClipRectMax().y)))
      dl->AddPolyline(pts, n, ps.color, 0, 1.0f);
  } else if (n == 1) {
    dl->AddCircleFilled(pts[0], 2.0f, ps.color, 8);
  }
}

}  // namespace

PaneColors paneColors() {
  PaneColors c;
  c.bg = ImGui::GetColorU32(ImGuiCol_FrameBg);
  c.border = ImGui::GetColorU32(ImGuiCol_Border);
  c.grid = withAlpha(ImGui::GetColorU32(ImGuiCol_Text), 0.10f);
  c.text = ImGui::GetColorU32(ImGuiCol_Text);
  c.dim = ImGui::GetColorU32(ImGuiCol_TextDisabled);
  return c;
}

/// Pane background. It is most of the pane's pixels, so it is drawn opaque without blending when
/// the GL path is up (same colour as the blend would give), else with ImDrawList.
void drawPaneBackground(ImDrawList* dl, const ImRect& pr, const PaneColors& c) {
  if (!glFillRect(dl, pr.Min, pr.Max, overWindowBg(c.bg)))
    dl->AddRectFilled(pr.Min, pr.Max, c.bg, ImGui::GetStyle().FrameRounding);
}

/// Time axis: vertical grid lines at nice steps and their labels below the plot area (labels
/// that would overlap their left neighbour or the "t [s]" caption are skipped).
void drawTimeAxis(ImDrawList* dl, const PaneLayout& L, const PlotMap& m, const PaneColors& c) {
  const ImRect& pr = L.pr;
  char buf[64];
  const char* axis = "t [s]";
  const ImVec2 axis_sz = ImGui::CalcTextSize(axis);
  const float axis_x = pr.Max.x - axis_sz.x;
  const float ly = pr.Max.y + 2.0f;
  dl->AddText(ImVec2(axis_x, ly), c.dim, axis);
  const double step = niceTickStep(m.span, std::max(2.0, L.pw / 90.0));
  double tick = std::ceil(m.t0 / step) * step;
  float last_right = -std::numeric_limits<float>::infinity();
  for (int guard = 0; tick <= m.t1 && guard < 200; ++guard, tick += step) {
    const float x = std::floor(m.X(tick)) + 0.5f;
    dl->AddLine(ImVec2(x, pr.Min.y), ImVec2(x, pr.Max.y), c.grid);
    formatTick(buf, sizeof buf, tick, step);
    const float w = ImGui::CalcTextSize(buf).x;
    const float lx = std::clamp(x - 0.5f * w, pr.Min.x, pr.Max.x - w);
    if (lx > last_right + 6.0f && lx + w < axis_x - 6.0f) {
      dl->AddText(ImVec2(lx, ly), c.text, buf);
      last_right = lx + w;
    }
  }
}

/// Value axis: the unit in the top left corner, horizontal grid lines at nice steps and their
/// labels left of the plot area (skipped where they would hit the unit or leave the item).
void drawValueAxis(ImDrawList* dl, const PaneLayout& L, const PlotMap& m, const PaneColors& c, const char* unit) {
  const ImRect &bb = L.bb, &pr = L.pr;
  char buf[64];
  const float unit_bottom = bb.Min.y + L.th;
  if (unit && unit[0]) {
    const ImVec4 clip(bb.Min.x, bb.Min.y, pr.Min.x - 2.0f, bb.Min.y + L.th);
    dl->AddText(nullptr, 0.0f, ImVec2(bb.Min.x, bb.Min.y), c.dim, unit, nullptr, 0.0f, &clip);
  }
  const double step = niceTickStep(m.yr, std::max(2.0, L.ph / 40.0));
  double tick = std::ceil(m.ylo / step) * step;
  for (int guard = 0; tick <= m.yhi && guard < 200; ++guard, tick += step) {
    const float y = std::floor(m.Y(tick)) + 0.5f;
    dl->AddLine(ImVec2(pr.Min.x, y), ImVec2(pr.Max.x, y), c.grid);
    formatTick(buf, sizeof buf, tick, step);
    const ImVec2 tsz = ImGui::CalcTextSize(buf);
    const float ty = y - 0.5f * tsz.y;
    if (unit && unit[0] && ty < unit_bottom) continue;
    if (ty < bb.Min.y - 1.0f || ty + tsz.y > pr.Max.y + 0.5f * tsz.y) continue;
    dl->AddText(ImVec2(pr.Min.x - 4.0f - tsz.x, ty), c.text, buf);
  }
}

/// All visible traces, in series order (later series on top). Expects the plot-area clip rect.
void drawTraces(ImDrawList* dl, Scratch& st, const PaneLayout& L, const PlotMap& m, const PlotSeries* series,
                int n_series) {
  ImVec2* pts = st.pts.data();
  for (int s = 0; s < n_series; ++s) {
    const PlotSeries& ps = series[s];
    if (!ps.visible || !ps.data || ps.data->empty()) continue;
    int first_in = 0;
    const int n = buildTrace(st, s, L, m, *ps.data, pts, &first_in);
    strokeTrace(dl, ps, pts, n, first_in, L);
  }
}

/// Cursor line at the mouse (not over the legend) and a dot on each visible series' nearest
/// sample. Expects the plot-area clip rect. Returns where the cursor is, for the tooltip.
PlotCursor drawCursor(ImDrawList* dl, const PaneInput& in, const PaneLayout& L, const PlotMap& m,
                      const PlotSeries* series, int n_series, const PaneColors& c) {
  PlotCursor cur;
  cur.on = (in.hovered || in.held) && L.pr.Contains(in.mouse) && in.legend_hover < 0;
  if (!cur.on) return cur;
  cur.tc = m.t0 + (in.mouse.x - L.pr.Min.x) / L.pw * m.span;
  const float x = std::floor(in.mouse.x) + 0.5f;
  dl->AddLine(ImVec2(x, L.pr.Min.y), ImVec2(x, L.pr.Max.y), withAlpha(c.text, 0.5f));
  for (int s = 0; s < n_series; ++s) {
    const PlotSeries& ps = series[s];
    if (!ps.visible || !ps.data || ps.data->empty()) continue;
    const std::size_t i = ps.data->nearest(cur.tc);
    const float v = ps.data->v(i);
    if (std::isfinite(v)) dl->AddCircleFilled(ImVec2(m.X(ps.data->t(i)), m.Y(v)), 3.0f, ps.color, 8);
  }
  return cur;
}

/// Legend entries on their plates: a filled swatch when visible, an outline when hidden, a frame
/// around the hovered one. Rows that do not fit in the plot area are dropped.
void drawLegend(ImDrawList* dl, const Scratch& st, const PaneLayout& L, int legend_hover, const PlotSeries* series,
                int n_series, const PaneColors& c) {
  const float rounding = ImGui::GetStyle().FrameRounding;
  const float th = L.th, sw = L.sw;
  for (int s = 0; s < n_series; ++s) {
    const PlotSeries& ps = series[s];
    const ImRect& r = st.legend[s];
    if (r.Max.y > L.pr.Max.y) break;  // no room
    const char* lab = ps.label ? ps.label : "";
    drawLabelPlate(dl, r.Min, r.Max, c);
    if (s == legend_hover) dl->AddRect(r.Min, r.Max, withAlpha(c.text, 0.4f), rounding);
    const ImVec2 sp(r.Min.x + 2.0f, r.Min.y + 1.0f + 0.5f * (th - sw));
    if (ps.visible)
      dl->AddRectFilled(sp, ImVec2(sp.x + sw, sp.y + sw), ps.color);
    else
      dl->AddRect(sp, ImVec2(sp.x + sw, sp.y + sw), ps.color);
    dl->AddText(ImVec2(sp.x + sw + 4.0f, r.Min.y + 1.0f), ps.visible ? c.text : c.dim, lab,
                ImGui::FindRenderedTextEnd(lab));
  }
}

/// "paused" note in the lower right corner of the plot area while not following.
void drawPausedNote(ImDrawList* dl, const ImRect& pr, const PaneColors& c) {
  const char* msg = "paused - double-click to follow";
  const ImVec2 msz = ImGui::CalcTextSize(msg);
  const ImVec2 mp(pr.Max.x - msz.x - 6.0f, pr.Max.y - msz.y - 3.0f);
  drawLabelPlate(dl, ImVec2(mp.x - 3.0f, mp.y - 1.0f), ImVec2(mp.x + msz.x + 3.0f, mp.y + msz.y + 1.0f), c);
  dl->AddText(mp, c.dim, msg);
}

/// Tooltip at the cursor: the cursor time (as many decimals as a pixel resolves) and each visible
/// series' nearest value, "-" where the series has no data within 2 % of the span.
void cursorTooltip(const PlotSeries* series, int n_series, const PlotMap& m, const PaneLayout& L, double tc,
                   const char* unit) {
  const ImGuiStyle& style = ImGui::GetStyle();
  ImGui::BeginTooltip();
  const int td = std::clamp(static_cast<int>(std::ceil(-std::log10(m.span / L.pw))), 0, 6);
  ImGui::Text("t = %.*f s", td, tc);
  float lab_w = 0.0f;
  for (int s = 0; s < n_series; ++s)
    if (series[s].visible && series[s].label)
      lab_w = std::max(lab_w, ImGui::CalcTextSize(series[s].label, ImGui::FindRenderedTextEnd(series[s].label)).x);
  const double tol = 0.02 * m.span;
  for (int s = 0; s < n_series; ++s) {
    const PlotSeries& ps = series[s];
    if (!ps.visible) continue;
    const char* lab = ps.label ? ps.label : "";
    ImGui::TextColored(ImGui::ColorConvertU32ToFloat4(ps.color), "%.*s",
                       static_cast<int>(ImGui::FindRenderedTextEnd(lab) - lab), lab);
    ImGui::SameLine(lab_w + 2.0f * style.ItemSpacing.x + style.WindowPadding.x);
    const SeriesBuffer* d = ps.data;
    if (!d || d->empty() || tc < d->tFront() - tol || tc > d->tBack() + tol) {
      ImGui::TextDisabled("-");
    } else {
      const float v = d->v(d->nearest(tc));
      ImGui::Text("%.5g %s", static_cast<double>(v), unit ? unit : "");
    }
  }
  ImGui::EndTooltip();
}

}  // namespace rbui::detail
