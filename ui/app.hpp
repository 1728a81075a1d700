#pragma once
// The workbench application: platform + workbench + panels, one frame at a time. The interactive
// run, the screenshot run and the scripted UI tests all go through frame().
#include <string>
#include <vector>

#include "panels.hpp"
#include "platform.hpp"
#include "workbench.hpp"

namespace rbui {

struct AppOptions {
  std::string vehicle;              ///< "" = last used (settings), else enroute_qc730
  std::string maneuver;             ///< start this maneuver right away
  std::string overlay;              ///< load this Log CSV v1 for overlay ...
  std::string overlay_mapping;      ///< ... or any CSV through this mapping
  bool replay = false;              ///< ... and replay its inputs
  std::vector<std::string> fragments;  ///< preset fragments merged over the vehicle
  std::string identify;             ///< "TOOL" or "TOOL=FILE": open the Identify panel and run it
  std::string diagnose;             ///< "LOG" or "LOG,HOLDOUT": open the Diagnosis panel and run it
  std::string diagnose_mapping;     ///< mapping for CSV logs of --diagnose
  long frames = 0;                  ///< > 0: stop after this many frames
  std::string screenshot;           ///< write the last frame as PNG (+ "<png>.layout" rectangles)
  double time_scale = 1.0;
  bool gimbal = false;              ///< start with the gimbal effect on
  bool hidden = false;              ///< invisible window (scripted tests)
  double frame_dt_s = 0.0;          ///< > 0: each frame advances this much wall time (deterministic)
  double prefill_s = 0.0;           ///< simulate this long before the first frame (full plots)
  std::string settings_dir;         ///< "" = $XDG_CONFIG_HOME or ~/.config, + /rotorbench
  bool persist = true;              ///< read and write layout and settings
  int width = 1600, height = 1000;
};

class App {
 public:
  std::string init(const AppOptions& o);
  /// One frame; false once the window was closed or the frame budget is used up.
  bool frame();
  /// Frames until closed (or o.frames), then the screenshot and settings. Returns an exit code.
  int run();
  void shutdown();

  Workbench& bench() { return wb_; }
  UiState& ui() { return ui_; }
  long framesDone() const { return frames_; }
  /// Whether the last frame's main panels tiled the window (their backgrounds left to the clear).
  bool panelsTile() const { return panels_tile_; }
  const std::vector<double>& frameTimesMs() const { return frame_ms_; }
  std::string writeLayout(const std::string& path) const;
  /// Open the Identify panel on a tool ("thrust" or "thrust=FILE") and run it; "" or the error.
  std::string startIdentify(const std::string& spec);

 private:
  void loadSettings();
  void saveSettings() const;

  AppOptions o_;
  Platform platform_;
  Workbench wb_;
  UiState ui_;
  std::string settings_dir_;
  long frames_ = 0;
  double last_t_ = -1.0;
  double last_frame_ms_ = 0.0;
  bool panels_tile_ = false;  ///< last frame's panels did not overlap: the clear is their background
  std::vector<double> frame_ms_;
};

}  // namespace rbui
