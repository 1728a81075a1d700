// `rotorbench gui` (and `rotorbench` alone): the interactive workbench.
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "app.hpp"
#include "commands.hpp"

namespace rbapp {

void addGuiCommand(CLI::App& app, Options* o) {
  o->gui = app.add_subcommand("gui", "open the interactive workbench (default with no command)");
  o->gui->add_option("--vehicle", o->vehicle, "vehicle preset name or TOML file");
  o->gui->add_option("--maneuver", o->maneuver, "start this maneuver");
  o->gui->add_option("--frames", o->frames, "stop after N frames (scripted runs)");
  o->gui->add_option("--screenshot", o->screenshot, "write the last frame as PNG (with --frames)");
  o->gui->add_option("--time-scale", o->time_scale, "simulated seconds per wall second (0.01..10)")->capture_default_str();
  o->gui->add_flag("--gimbal", o->gimbal, "start on the three-axis gimbal stand");
  o->gui->add_flag("--hidden", o->hidden, "do not show the window");
  o->gui->add_option("--frame-dt", o->frame_dt, "advance this much wall time per frame [s] (deterministic runs)");
  o->gui->add_option("--prefill", o->prefill, "simulate this long before the first frame [s] (full plots)");
  o->gui->add_option("--overlay", o->overlay, "Log CSV v1 to overlay on the plots");
  o->gui->add_option("--overlay-mapping", o->overlay_mapping,
                     "read the overlay through this mapping (presets/logs/NAME or a file)");
  o->gui->add_flag("--replay", o->replay, "replay the overlay's inputs through the model");
  o->gui->add_option("--fragment", o->fragments, "merge a preset fragment over the vehicle (repeatable)");
  o->gui->add_option("--diagnose", o->diagnose,
                     "open the Diagnosis panel and diagnose LOG (or LOG,HOLDOUT) on the vehicle");
  o->gui->add_option("--diagnose-mapping", o->diagnose_mapping, "mapping for CSV logs of --diagnose");
  o->gui->add_option("--identify", o->identify,
                     "open the Identify panel and run TOOL (bifilar, inertia, thrust, throttle, step, prop), "
                     "optionally on FILE: TOOL or TOOL=FILE");
  o->gui->add_option("--window", o->window_size, "window size WxH in pixels")->capture_default_str();
  o->gui->add_flag("--frame-stats", o->frame_stats, "print median and 95th-percentile frame time at exit");
  o->gui->add_flag("--no-persist", o->no_persist, "neither read nor write the saved layout and settings");
}

int cmdGui(const Options& o) {
  if (!(o.time_scale >= 0.01 && o.time_scale <= 10.0)) {
    std::fprintf(stderr, "error: --time-scale must be in [0.01, 10]\n");
    return 2;
  }
  if (!o.screenshot.empty() && o.frames <= 0) {
    std::fprintf(stderr, "error: --screenshot needs --frames N\n");
    return 2;
  }
  rbui::AppOptions a;
  a.vehicle = (o.gui && o.gui->count("--vehicle")) ? o.vehicle : "";
  a.maneuver = (o.gui && o.gui->count("--maneuver")) ? o.maneuver : "";
  a.frames = o.frames;
  a.screenshot = o.screenshot;
  a.time_scale = o.time_scale;
  a.gimbal = o.gimbal;
  a.hidden = o.hidden;
  a.frame_dt_s = o.frame_dt > 0.0 ? o.frame_dt : (o.frames > 0 ? 1.0 / 60.0 : 0.0);
  a.prefill_s = o.prefill;
  {
    int w = 0, h = 0;
    char x = 0;
    std::istringstream ss(o.window_size);
    if (!(ss >> w >> x >> h) || x != 'x' || w < 640 || h < 480 || w > 8192 || h > 8192) {
      std::fprintf(stderr, "error: --window: expected WxH with W >= 640 and H >= 480, got \"%s\"\n",
                   o.window_size.c_str());
      return 2;
    }
    a.width = w;
    a.height = h;
  }
  a.overlay = o.overlay;
  a.overlay_mapping = o.overlay_mapping;
  a.replay = o.replay;
  a.fragments = o.fragments;
  a.identify = o.identify;
  a.diagnose = o.diagnose;
  a.diagnose_mapping = o.diagnose_mapping;
  if (o.replay && o.overlay.empty()) {
    std::fprintf(stderr, "error: --replay needs --overlay FILE\n");
    return 2;
  }
  a.persist = !o.no_persist && o.frames <= 0;  // scripted runs neither read nor change the user's layout
  rbui::App app;
  const std::string err = app.init(a);
  if (!err.empty()) {
    std::fprintf(stderr, "error: %s\n", err.c_str());
    return 2;
  }
  const int rc = app.run();
  if (o.frame_stats) {
    std::vector<double> t = app.frameTimesMs();
    if (t.size() > 10) t.erase(t.begin(), t.begin() + 10);  // first frames build fonts and caches
    std::sort(t.begin(), t.end());
    if (!t.empty())
      std::printf("frames %zu  median %.2f ms  p95 %.2f ms  max %.2f ms\n", t.size(), t[t.size() / 2],
                  t[std::min(t.size() - 1, t.size() * 95 / 100)], t.back());
  }
  const std::string status = app.bench().status();
  app.shutdown();
  if (!status.empty()) std::printf("status: %s\n", status.c_str());
  return rc;
}

}  // namespace rbapp
