#include "app.hpp"

#include "gl_lines.hpp"

#include <GLFW/glfw3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace rbui {

namespace {
std::string defaultSettingsDir() {
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x) return std::string(x) + "/rotorbench";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.config/rotorbench";
  return ".rotorbench";
}

// True when the five main panels and the status bar do not overlap (the default layout, or any tiling the user
// made): then each pixel belongs to at most one of them and the clear can be their background.
// Identify and Diagnosis float over the plots and keep their own opaque background.
bool panelsTileIn(const UiState& ui) {
  static const char* const kTiled[] = {"Vehicle", "Inputs", "Plots", "3D view", "Maneuvers", "status"};
  std::vector<const UiState::Rect*> r;
  for (const UiState::Rect& x : ui.rects)
    for (const char* name : kTiled)
      if (x.name == name) r.push_back(&x);
  for (std::size_t i = 0; i < r.size(); ++i)
    for (std::size_t j = i + 1; j < r.size(); ++j) {
      // Overlap of more than a pixel (shared borders are fine).
      const float w = std::min(r[i]->max.x, r[j]->max.x) - std::max(r[i]->min.x, r[j]->min.x);
      const float h = std::min(r[i]->max.y, r[j]->max.y) - std::max(r[i]->min.y, r[j]->min.y);
      if (w > 1.0f && h > 1.0f) return false;
    }
  return true;
}
}  // namespace

std::string App::init(const AppOptions& o) {
  o_ = o;
  settings_dir_ = o.settings_dir.empty() ? defaultSettingsDir() : o.settings_dir;
  PlatformOptions po;
  po.width = o.width;
  po.height = o.height;
  po.visible = !o.hidden;
  po.vsync = o.frame_dt_s <= 0.0;  // fixed-step (scripted, timed) runs must not wait for the display
  po.ini_path = o.persist ? settings_dir_ + "/imgui.ini" : "";
  const char* assets_env = std::getenv("ROTORBENCH_ASSETS");
  const std::string assets = assets_env && *assets_env ? assets_env : ROTORBENCH_ASSETS;
  // assets/fonts/ui.ttf, when the user puts one there; else the system font CMake found.
  const std::string asset_font = assets + "/fonts/ui.ttf";
  po.font_path = std::filesystem::exists(asset_font) ? asset_font : std::string(ROTORBENCH_UI_FONT);
  std::string err = platform_.init(po);
  if (!err.empty()) return err;
  const std::string lines_err = glLinesInit(assets);
  if (!lines_err.empty()) std::fprintf(stderr, "warning: %s (plots drawn without the GL line path)\n", lines_err.c_str());
  wb_.rescanPresets();
  std::string vehicle = o.vehicle;
  if (o.persist) loadSettings();
  if (vehicle.empty()) vehicle = wb_.vehicleName().empty() ? "enroute_qc730" : wb_.vehicleName();
  err = wb_.loadVehicle(vehicle);
  if (!err.empty()) return err;
  for (const std::string& f : o.fragments) {
    err = wb_.applyFragment(f);
    if (!err.empty()) return err;
  }
  if (!o.identify.empty()) {
    err = startIdentify(o.identify);
    if (!err.empty()) return err;
  }
  if (!o.diagnose.empty()) {
    DiagnosisSession& d = ui_.diagnosis;
    const std::size_t comma = o.diagnose.find(',');
    d.log_file = o.diagnose.substr(0, comma);
    d.holdout_file = comma == std::string::npos ? "" : o.diagnose.substr(comma + 1);
    d.mapping = o.diagnose_mapping;
    ui_.show_diagnosis = true;
    err = d.start(wb_.vehicleName());
    if (!err.empty()) return err;
    // A scripted run (--frames) shows the finished diagnosis; interactively it runs on.
    if (o.frames > 0) {
      d.wait();
      if (!d.error.empty()) return d.error;
    }
  }
  if (o.gimbal) {
    err = wb_.setEffect(rb::Effect::Gimbal, true);
    if (!err.empty()) return err;
  }
  wb_.time_scale = o.time_scale;
  if (!o.maneuver.empty()) {
    err = wb_.startManeuver(o.maneuver);
    if (!err.empty()) return err;
  }
  if (!o.overlay.empty()) {
    err = wb_.loadOverlay(o.overlay, o.overlay_mapping);
    if (!err.empty()) return err;
    if (o.replay) {
      err = wb_.startReplay();
      if (!err.empty()) return err;
    }
  }
  if (o.prefill_s > 0.0) {
    const double scale = wb_.time_scale;
    wb_.time_scale = 1.0;
    for (double t = 0; t < o.prefill_s; t += 0.02) wb_.advance(0.02);
    wb_.time_scale = scale;
      ui_.plot_span_s = std::fmin(60.0, o.prefill_s);  // show all of it
  }
  return "";
}

std::string App::startIdentify(const std::string& spec) {
  const std::size_t eq = spec.find('=');
  bool ok = false;
  IdentifySession& s = ui_.identify;
  s.tool = identToolFromName(spec.substr(0, eq), &ok);
  if (!ok) return "--identify: unknown tool \"" + spec.substr(0, eq) + "\" (bifilar, inertia, thrust, throttle, step, prop)";
  if (eq != std::string::npos) {
    const std::string file = spec.substr(eq + 1);
    switch (s.tool) {
      case IdentTool::Bifilar: s.rig_file = file; break;
      case IdentTool::Components: s.components_file = file; break;
      case IdentTool::Thrust:
      case IdentTool::Throttle: s.stand_file = file; break;
      case IdentTool::Step: s.step_file = file; break;
      case IdentTool::Prop: s.prop_db = file; break;
    }
  }
  ui_.show_identify = true;
  return s.run();
}

bool App::frame() {
  if (platform_.shouldClose()) return false;
  const auto t0 = std::chrono::steady_clock::now();
  const double now = glfwGetTime();
  const double wall_dt = o_.frame_dt_s > 0.0 ? o_.frame_dt_s : (last_t_ < 0.0 ? 1.0 / 60.0 : now - last_t_);
  last_t_ = now;
  platform_.beginFrame();
  glLinesNewFrame();
  wb_.advance(wall_dt);
  platform_.setPanelBackgrounds(!panels_tile_);
  ui_.rects.clear();
  const ImVec2 display = ImGui::GetIO().DisplaySize;
  placeNext("Vehicle", display);
  drawVehiclePanel(wb_, ui_);
  placeNext("Inputs", display);
  drawInputsPanel(wb_, ui_);
  placeNext("Plots", display);
  drawPlotsPanel(wb_, ui_);
  placeNext("3D view", display);
  drawViewPanel(wb_, ui_);
  placeNext("Maneuvers", display);
  drawManeuversPanel(wb_, ui_);
  if (ui_.show_identify) {
    placeNext("Identify", display);
    drawIdentifyPanel(wb_, ui_);
  }
  if (ui_.show_diagnosis) {
    placeNext("Diagnosis", display);
    drawDiagnosisPanel(wb_, ui_);
  }
  drawStatusBar(wb_, ui_, last_frame_ms_);
  panels_tile_ = panelsTileIn(ui_);
  platform_.render();
  ++frames_;
  const bool last = o_.frames > 0 && frames_ >= o_.frames;
  if (last && !o_.screenshot.empty()) {
    const std::string err = platform_.screenshot(o_.screenshot);
    if (!err.empty()) std::fprintf(stderr, "error: %s\n", err.c_str());
    writeLayout(o_.screenshot + ".layout");
  }
  platform_.swap();
  last_frame_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  frame_ms_.push_back(last_frame_ms_);
  return !last;
}

int App::run() {
  while (frame()) {
  }
  if (o_.persist) saveSettings();
  return 0;
}

std::string App::writeLayout(const std::string& path) const {
  std::ofstream f(path);
  if (!f) return path + ": cannot write";
  int w = 0, h = 0;
  platform_.framebufferSize(&w, &h);
  f << "framebuffer " << w << " " << h << "\n";
  for (const UiState::Rect& r : ui_.rects)
    f << "rect " << r.min.x << " " << r.min.y << " " << r.max.x << " " << r.max.y << " " << r.name << "\n";
  return "";
}

void App::loadSettings() {
  std::ifstream f(settings_dir_ + "/settings.txt");
  std::string line;
  while (std::getline(f, line)) {
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos) continue;
    const std::string k = line.substr(0, eq), v = line.substr(eq + 1);
    if (k == "vehicle" && o_.vehicle.empty()) wb_.loadVehicle(v);
    else if (k == "plot_span_s") ui_.plot_span_s = std::atof(v.c_str());
    else if (k == "record_path") ui_.record_path = v;
  }
}

void App::saveSettings() const {
  std::error_code ec;
  std::filesystem::create_directories(settings_dir_, ec);
  std::ofstream f(settings_dir_ + "/settings.txt");
  f << "vehicle=" << wb_.vehicleName() << "\n";
  f << "plot_span_s=" << ui_.plot_span_s << "\n";
  f << "record_path=" << ui_.record_path << "\n";
}

void App::shutdown() {
  glLinesShutdown();
  platform_.shutdown();
}

}  // namespace rbui
