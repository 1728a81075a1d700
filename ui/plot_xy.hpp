#pragma once
// An x-y plot for identification results (data points against a fitted curve, residuals):
// linear axes fitted to the data, nice ticks, a legend, and the nearest point under the cursor.
// Drawn with ImDrawList like the time plots (plot.hpp).
#include <imgui.h>

namespace rbui {

struct XYSeries {
  const char* label;
  const double* x;
  const double* y;
  int n;
  ImU32 color;
  bool points;  ///< markers (measured data) rather than a polyline (fit)
};

/// Draw one x-y plot. Axes span every finite point of every series (with a 5 % margin); the
/// tooltip shows the nearest point within 8 px. `size` follows ImGui's CalcItemSize rules.
/// Returns true if hovered.
bool xyPlot(const char* id, const ImVec2& size, const XYSeries* series, int n_series, const char* x_label,
            const char* y_label);

}  // namespace rbui
