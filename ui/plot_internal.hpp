// Internal to the time-series plot widget (plot.cpp, plot_draw.cpp): the per-widget scratch,
// the per-frame pane geometry, value mapping, colours and cursor that timePlot's stages pass
// along, and the drawing stages. Public interface: plot.hpp.
#pragma once

#include <algorithm>
#include <vector>

#include <imgui.h>
#include <imgui_internal.h>

#include "plot.hpp"

namespace rbui::detail {

struct Scratch {
  std::vector<float> mins, maxs;        // columns * series
  std::vector<unsigned char> has;       // columns * series
  std::vector<ImVec2> pts;              // polyline of one series
  std::vector<ImRect> legend;           // legend entry rects, one per series
  int press_legend = -1;                // legend entry under the current press, -1: none
  bool panning = false;                 // current press may pan the time axis
  bool dragging = false;                // ... and has moved past the drag threshold
  float press_x = 0.0f;                 // mouse x and right edge at the press (pan anchor)
  double press_t_end = 0.0;
};

/// Geometry of one pane this frame: the item rect, the plot area inside the tick labels and the
/// min/max column layout.
struct PaneLayout {
  ImRect bb;                   // whole item
  ImRect pr;                   // plot area (traces, grid)
  float th = 0.0f;             // text line height
  float sw = 0.0f;             // legend swatch size
  float pw = 1.0f, ph = 1.0f;  // plot area size, at least 1 px
  float colw = 1.0f;           // pixels per min/max column
  int cols = 1;                // min/max columns across the plot area
};

/// The mouse as this pane sees it this frame.
struct PaneInput {
  bool hovered = false, held = false, released_on_item = false;
  ImVec2 mouse;
  int legend_hover = -1;  // legend entry under the mouse, -1: none
};

/// The visible window [t0, t1] x [ylo, yhi] and its mapping to the plot area.
struct PlotMap {
  double span = 1.0, t0 = 0.0, t1 = 1.0;
  double t1e = 1.0;  // t1 nudged up: the bins are half-open [t0, t1e)
  double ylo = 0.0, yhi = 1.0, yr = 1.0;
  float x_per_s = 1.0f;
  ImRect pr;
  float ph = 1.0f;

  float X(double t) const { return pr.Min.x + static_cast<float>((t - t0) * x_per_s); }
  /// Screen y of value v, clamped to a few plot heights beyond the area (huge outliers would
  /// otherwise give coordinates the rasteriser handles badly).
  float Y(double v) const {
    double y = pr.Max.y - (v - ylo) / yr * ph;
    y = std::clamp(y, static_cast<double>(pr.Min.y) - 4.0 * ph, static_cast<double>(pr.Max.y) + 4.0 * ph);
    return static_cast<float>(y);
  }
};

/// Style colours of a pane, fetched once per frame.
struct PaneColors {
  ImU32 bg, border, grid, text, dim;
};

/// Where the cursor line is this frame (on = false: no cursor).
struct PlotCursor {
  bool on = false;
  double tc = 0.0;  // time under the mouse
};

// Drawing stages, back to front (plot_draw.cpp).
PaneColors paneColors();
void drawPaneBackground(ImDrawList* dl, const ImRect& pr, const PaneColors& c);
void drawTimeAxis(ImDrawList* dl, const PaneLayout& L, const PlotMap& m, const PaneColors& c);
void drawValueAxis(ImDrawList* dl, const PaneLayout& L, const PlotMap& m, const PaneColors& c, const char* unit);
void drawTraces(ImDrawList* dl, Scratch& st, const PaneLayout& L, const PlotMap& m, const PlotSeries* series,
                int n_series);
PlotCursor drawCursor(ImDrawList* dl, const PaneInput& in, const PaneLayout& L, const PlotMap& m,
                      const PlotSeries* series, int n_series, const PaneColors& c);
void drawLegend(ImDrawList* dl, const Scratch& st, const PaneLayout& L, int legend_hover, const PlotSeries* series,
                int n_series, const PaneColors& c);
void drawPausedNote(ImDrawList* dl, const ImRect& pr, const PaneColors& c);
void cursorTooltip(const PlotSeries* series, int n_series, const PlotMap& m, const PaneLayout& L, double tc,
                   const char* unit);

}  // namespace rbui::detail
