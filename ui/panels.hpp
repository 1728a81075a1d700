#pragma once
// One function per panel (one file each). They read and change the Workbench and the UI-only
// state below; none of them knows about GLFW or OpenGL.
#include <imgui.h>

#include <array>
#include <string>
#include <vector>

#include "diagnosis_session.hpp"
#include "identify_session.hpp"
#include "plot.hpp"
#include "view3d.hpp"
#include "workbench.hpp"

namespace rbui {

struct UiState {
  std::array<PlotView, 4> plots;  ///< Euler, rates, rotor speeds, thrust / inputs
  double plot_span_s = 10.0;
  std::array<std::array<bool, 16>, 4> series_visible;  ///< legend toggles per pane
  int fourth_pane = 0;                                 ///< 0: thrust, 1: motor inputs
  float column_px = 1.0f;                              ///< plot decimation: pixels per column
  UiState() {
    for (std::array<bool, 16>& a : series_visible) a.fill(true);
  }
  Camera camera;
  bool camera_set = false;
  std::string record_path = "rotorbench_log.csv";
  std::string vehicle_error;
  /// Screen rectangles of the last frame's plot panes and panels, for the layout sidecar
  /// the screenshot tests read.
  struct Rect {
    std::string name;
    ImVec2 min, max;
  };
  std::vector<Rect> rects;
  bool show_identify = false;  ///< the Identify panel is open
  IdentifySession identify;
  std::string identify_message;  ///< result of the last write / apply
  bool show_diagnosis = false;  ///< the Diagnosis panel is open
  DiagnosisSession diagnosis;
  std::string diagnosis_message;  ///< result of the last "switch on"
  void addRect(const std::string& name, const ImVec2& a, const ImVec2& b) { rects.push_back({name, a, b}); }
};

void drawVehiclePanel(Workbench& wb, UiState& ui);
void drawInputsPanel(Workbench& wb, UiState& ui);
void drawManeuversPanel(Workbench& wb, UiState& ui);
void drawPlotsPanel(Workbench& wb, UiState& ui);
void drawViewPanel(Workbench& wb, UiState& ui);
void drawIdentifyPanel(Workbench& wb, UiState& ui);
void drawDiagnosisPanel(Workbench& wb, UiState& ui);
void drawStatusBar(Workbench& wb, UiState& ui, double frame_ms);
/// Place a panel on first use (later runs take the saved layout from the ini file).
void placeNext(const char* panel, const ImVec2& display);

}  // namespace rbui
