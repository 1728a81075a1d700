// 3D view panel, status bar and the first-run layout.
#include <cmath>

#include "panels.hpp"

namespace rbui {

void drawViewPanel(Workbench& wb, UiState& ui) {
  ImGui::Begin("3D view");
  const ImVec2 p = ImGui::GetWindowPos(), s = ImGui::GetWindowSize();
  ui.addRect("3D view", p, ImVec2(p.x + s.x, p.y + s.y));
  const rb::Vehicle& v = wb.sim().model().vehicle();
  if (!ui.camera_set) {
    ui.camera = defaultCameraFor(v);
    ui.camera_set = true;
  }
  const rb::State& x = wb.sim().state();
  double w[rb::kMaxRotors], T[rb::kMaxRotors];
  for (int i = 0; i < rb::kMaxRotors; ++i) {
    w[i] = x.w()[i];
    T[i] = wb.terms().thrust_N[i];
  }
  VehicleView vv;
  vv.vehicle = &v;
  vv.p_W = x.p_W();
  vv.q_WB = x.q_WB();
  vv.rotor_speed_rad_s = w;
  vv.thrust_N = T;
  vv.time_s = wb.sim().time();
  vv.gimbal = v.effects.on(rb::Effect::Gimbal);
  const Eigen::Vector3d e = rb::quatToEuler321(x.q_WB()) * (180.0 / rb::kPi);
  ImGui::Text("phi %+6.1f  theta %+6.1f  psi %+6.1f deg   alt %.2f m   %s", e[0], e[1], e[2], -x.p_W()[2],
              vv.gimbal ? "(gimbal stand)" : "");
  vehicleView3D("view3d", ImGui::GetContentRegionAvail(), &ui.camera, vv);
  ImGui::End();
}

void drawStatusBar(Workbench& wb, UiState& ui, double frame_ms) {
  const ImGuiViewport* vp = ImGui::GetMainViewport();
  const float h = ImGui::GetFrameHeight() + 6;
  ImGui::SetNextWindowPos(ImVec2(vp->Pos.x, vp->Pos.y + vp->Size.y - h));
  ImGui::SetNextWindowSize(ImVec2(vp->Size.x, h));
  ImGui::Begin("##status", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav);
  ui.addRect("status", ImGui::GetWindowPos(),
             ImVec2(ImGui::GetWindowPos().x + ImGui::GetWindowSize().x, ImGui::GetWindowPos().y + ImGui::GetWindowSize().y));
  const rb::Simulation& s = wb.sim();
  if (ImGui::SmallButton(ui.show_identify ? "Identify [x]" : "Identify")) ui.show_identify = !ui.show_identify;
  ImGui::SameLine();
  if (ImGui::SmallButton(ui.show_diagnosis ? "Diagnosis [x]" : "Diagnosis")) ui.show_diagnosis = !ui.show_diagnosis;
  ImGui::SameLine();
  ImGui::Text("t = %8.3f s   %s   x%.2f   dt %g s %s   drive: %s   frame %.1f ms", s.time(),
              wb.paused ? "PAUSED" : "running", wb.time_scale, s.options().dt_s, rb::toString(s.options().integrator),
              toString(wb.drive()), frame_ms);
  if (!wb.status().empty()) {
    ImGui::SameLine();
    ImGui::TextColored(ImVec4(1.0f, 0.35f, 0.3f, 1.0f), "   %s", wb.status().c_str());
  }
  ImGui::End();
}

void placeNext(const char* panel, const ImVec2& d) {
  const float bar = ImGui::GetFrameHeight() + 6, H = d.y - bar;
  const float left = 400, right = 0.32f * d.x, mid = d.x - left - right;
  const std::string p = panel;
  ImVec2 pos, size;
  if (p == "Vehicle") pos = ImVec2(0, 0), size = ImVec2(left, 0.52f * H);
  else if (p == "Inputs") pos = ImVec2(0, 0.52f * H), size = ImVec2(left, 0.48f * H);
  else if (p == "Plots") pos = ImVec2(left, 0), size = ImVec2(mid, H);
  else if (p == "Identify" || p == "Diagnosis") pos = ImVec2(left, 0), size = ImVec2(mid, H);  // over the plots
  else if (p == "3D view") pos = ImVec2(left + mid, 0), size = ImVec2(right, 0.58f * H);
  else pos = ImVec2(left + mid, 0.58f * H), size = ImVec2(right, 0.42f * H);
  ImGui::SetNextWindowPos(pos, ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(size, ImGuiCond_FirstUseEver);
}

}  // namespace rbui
