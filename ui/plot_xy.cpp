#include "plot_xy.hpp"

#include <imgui_internal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "plot.hpp"

namespace rbui {
namespace {

struct Range {
  double lo = INFINITY, hi = -INFINITY;
  void add(double v) {
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  // A padded range that is never empty (a single value gets +-1 or +-10 %).
  void finish() {
    if (!(lo <= hi)) lo = 0.0, hi = 1.0;
    if (hi - lo <= 1e-12 * std::max(1.0, std::fabs(hi))) {
      const double d = lo == 0.0 ? 1.0 : 0.1 * std::fabs(lo);
      lo -= d, hi += d;
    }
    const double m = 0.05 * (hi - lo);
    lo -= m, hi += m;
  }
};

void tickLabel(char* buf, std::size_t n, double v, double step) {
  if (std::fabs(v) < 1e-12 * step) v = 0.0;
  const double a = std::fabs(step);
  if (a >= 1e-3 && a < 1e5) {
    const int dec = std::max(0, static_cast<int>(std::ceil(-std::log10(a) - 1e-9)));
    std::snprintf(buf, n, "%.*f", dec, v);
  } else {
    std::snprintf(buf, n, "%.2g", v);
  }
}

}  // namespace

bool xyPlot(const char* id, const ImVec2& size, const XYSeries* series, int n_series, const char* x_label,
            const char* y_label) {
  ImGuiWindow* window = ImGui::GetCurrentWindow();
  if (window->SkipItems) return false;
  const ImGuiID gid = window->GetID(id);
  ImVec2 sz = ImGui::CalcItemSize(size, ImGui::GetContentRegionAvail().x, 220.0f);
  sz.x = std::max(sz.x, 160.0f);
  sz.y = std::max(sz.y, 110.0f);
  const ImVec2 origin = window->DC.CursorPos;
  const ImRect bb(origin, ImVec2(origin.x + sz.x, origin.y + sz.y));
  ImGui::ItemSize(bb);
  if (!ImGui::ItemAdd(bb, gid)) return false;
  const bool hovered = ImGui::ItemHoverable(bb, gid);

  Range rx, ry;
  for (int s = 0; s < n_series; ++s)
    for (int i = 0; i < series[s].n; ++i)
      if (std::isfinite(series[s].x[i]) && std::isfinite(series[s].y[i])) rx.add(series[s].x[i]), ry.add(series[s].y[i]);
  rx.finish();
  ry.finish();

  const float lh = ImGui::GetTextLineHeight();
  const ImRect pr(ImVec2(bb.Min.x + 64.0f, bb.Min.y + lh + 6.0f), ImVec2(bb.Max.x - 8.0f, bb.Max.y - 2.0f * lh - 6.0f));
  ImDrawList* dl = window->DrawList;
  const ImU32 col_bg = ImGui::GetColorU32(ImGuiCol_FrameBg), col_grid = IM_COL32(255, 255, 255, 28);
  const ImU32 col_text = ImGui::GetColorU32(ImGuiCol_Text), col_dim = ImGui::GetColorU32(ImGuiCol_TextDisabled);
  dl->AddRectFilled(pr.Min, pr.Max, col_bg);
  const auto sx = [&](double x) { return static_cast<float>(pr.Min.x + (x - rx.lo) / (rx.hi - rx.lo) * pr.GetWidth()); };
  const auto sy = [&](double y) { return static_cast<float>(pr.Max.y - (y - ry.lo) / (ry.hi - ry.lo) * pr.GetHeight()); };
  char buf[48];
  const double xs = niceTickStep(rx.hi - rx.lo, std::max(2.0, pr.GetWidth() / 90.0));
  for (double v = std::ceil(rx.lo / xs) * xs; v <= rx.hi; v += xs) {
    const float x = sx(v);
    dl->AddLine(ImVec2(x, pr.Min.y), ImVec2(x, pr.Max.y), col_grid);
    tickLabel(buf, sizeof buf, v, xs);
    dl->AddText(ImVec2(x - 0.5f * ImGui::CalcTextSize(buf).x, pr.Max.y + 2.0f), col_text, buf);
  }
  const double ys = niceTickStep(ry.hi - ry.lo, std::max(2.0, pr.GetHeight() / 40.0));
  for (double v = std::ceil(ry.lo / ys) * ys; v <= ry.hi; v += ys) {
    const float y = sy(v);
    dl->AddLine(ImVec2(pr.Min.x, y), ImVec2(pr.Max.x, y), col_grid);
    tickLabel(buf, sizeof buf, v, ys);
    dl->AddText(ImVec2(pr.Min.x - 4.0f - ImGui::CalcTextSize(buf).x, y - 0.5f * lh), col_text, buf);
  }
  if (x_label) {
    const ImVec2 ts = ImGui::CalcTextSize(x_label);
    dl->AddText(ImVec2(0.5f * (pr.Min.x + pr.Max.x - ts.x), pr.Max.y + lh + 4.0f), col_dim, x_label);
  }
  if (y_label) dl->AddText(ImVec2(bb.Min.x, bb.Min.y), col_dim, y_label);

  dl->PushClipRect(pr.Min, pr.Max, true);
  for (int s = 0; s < n_series; ++s) {
    const XYSeries& se = series[s];
    if (se.points) {
      for (int i = 0; i < se.n; ++i) {
        if (!std::isfinite(se.x[i]) || !std::isfinite(se.y[i])) continue;
        const ImVec2 p(sx(se.x[i]), sy(se.y[i]));
        dl->AddRectFilled(ImVec2(p.x - 1.5f, p.y - 1.5f), ImVec2(p.x + 1.5f, p.y + 1.5f), se.color);
      }
    } else {
      ImVec2 prev;
      bool have = false;
      for (int i = 0; i < se.n; ++i) {
        if (!std::isfinite(se.x[i]) || !std::isfinite(se.y[i])) {
          have = false;
          continue;
        }
        const ImVec2 p(sx(se.x[i]), sy(se.y[i]));
        if (have) dl->AddLine(prev, p, se.color, 1.5f);
        prev = p;
        have = true;
      }
    }
  }
  dl->PopClipRect();

  // Legend along the top edge, right of the y label.
  float lx = bb.Min.x + 64.0f + (y_label ? ImGui::CalcTextSize(y_label).x + 12.0f : 0.0f);
  for (int s = 0; s < n_series; ++s) {
    dl->AddRectFilled(ImVec2(lx, bb.Min.y + 4.0f), ImVec2(lx + 10.0f, bb.Min.y + lh - 2.0f), series[s].color);
    dl->AddText(ImVec2(lx + 14.0f, bb.Min.y), col_text, series[s].label);
    lx += 24.0f + ImGui::CalcTextSize(series[s].label).x;
  }

  if (hovered) {
    const ImVec2 m = ImGui::GetIO().MousePos;
    float best = 64.0f;  // (8 px)^2
    int bs = -1, bi = -1;
    for (int s = 0; s < n_series; ++s)
      for (int i = 0; i < series[s].n; ++i) {
        const float dx = sx(series[s].x[i]) - m.x, dy = sy(series[s].y[i]) - m.y;
        if (dx * dx + dy * dy < best) best = dx * dx + dy * dy, bs = s, bi = i;
      }
    if (bs >= 0) ImGui::SetTooltip("%s\nx = %.6g\ny = %.6g", series[bs].label, series[bs].x[bi], series[bs].y[bi]);
  }
  return hovered;
}

}  // namespace rbui
