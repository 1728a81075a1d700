#include "platform.hpp"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>
#include <stb/stb_image_write.h>
#include <stb/stb_truetype.h>

#include <GL/gl.h>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <iterator>
#include <fstream>
#include <vector>

namespace rbui {

namespace {
// Framebuffer clear and panel background colour (Dear ImGui's dark WindowBg, made opaque).
constexpr float kClear[3] = {0.06f, 0.06f, 0.06f};
}  // namespace

std::string checkTrueTypeFont(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return "cannot read the file";
  const std::vector<unsigned char> data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (data.size() < 16) return "not a TrueType font (too short)";
  const int offset = stbtt_GetFontOffsetForIndex(data.data(), 0);
  if (offset < 0 || static_cast<std::size_t>(offset) + 12 > data.size()) return "not a TrueType font";
  // stb_truetype does no range checking, so check the table directory against the file first: a
  // truncated font would otherwise be read past its end.
  const auto u16 = [&](std::size_t at) { return static_cast<std::size_t>(data[at] << 8 | data[at + 1]); };
  const auto u32 = [&](std::size_t at) { return u16(at) << 16 | u16(at + 2); };
  const std::size_t n_tables = u16(static_cast<std::size_t>(offset) + 4);
  const std::size_t dir = static_cast<std::size_t>(offset) + 12;
  if (dir + 16 * n_tables > data.size()) return "truncated TrueType font (table directory)";
  for (std::size_t t = 0; t < n_tables; ++t) {
    const std::size_t at = u32(dir + 16 * t + 8), len = u32(dir + 16 * t + 12);
    if (at > data.size() || len > data.size() - at) {
      std::string tag(reinterpret_cast<const char*>(&data[dir + 16 * t]), 4);
      for (char& c : tag)
        if (c < 32 || c > 126) c = '?';
      return "truncated TrueType font (table " + tag + ")";
    }
  }
  stbtt_fontinfo info;
  if (!stbtt_InitFont(&info, data.data(), offset)) return "not a TrueType font";
  return "";
}


namespace {
std::string g_glfw_error;
void onGlfwError(int code, const char* what) { g_glfw_error = "GLFW error " + std::to_string(code) + ": " + what; }
}  // namespace

Platform::~Platform() { shutdown(); }

std::string Platform::init(const PlatformOptions& o) {
  glfwSetErrorCallback(onGlfwError);
  if (!glfwInit()) return "cannot initialise GLFW (no display? run under xvfb-run): " + g_glfw_error;
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, o.visible ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_SAMPLES, 0);  // ImGui antialiases its own lines; MSAA only costs fill rate
  window_ = glfwCreateWindow(o.width, o.height, "Rotorbench", nullptr, nullptr);
  if (!window_) return "cannot open an OpenGL 3.3 core window: " + g_glfw_error;
  glfwMakeContextCurrent(window_);
  glfwSwapInterval(o.vsync ? 1 : 0);
  IMGUI_CHECKVERSION();
  ImGui::SetCurrentContext(ImGui::CreateContext());
  ImGuiIO& io = ImGui::GetIO();
  ini_path_ = o.ini_path;
  if (!ini_path_.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(ini_path_).parent_path(), ec);
  }
  io.IniFilename = ini_path_.empty() ? nullptr : ini_path_.c_str();
  io.ConfigFlags |= ImGuiConfigFlags_NavEnableKeyboard;
  if (!o.font_path.empty()) {
    // A font that is missing or does not parse leaves Dear ImGui's built-in font, with a warning
    // (checked here: Dear ImGui asserts on a malformed font when it builds its atlas).
    const std::string why = checkTrueTypeFont(o.font_path);
    if (!why.empty() || !io.Fonts->AddFontFromFileTTF(o.font_path.c_str(), o.font_px))
      std::fprintf(stderr, "warning: %s: %s; Dear ImGui's built-in font is used\n", o.font_path.c_str(),
                   why.empty() ? "cannot load the font" : why.c_str());
  }
  ImGui::StyleColorsDark();
  ImGuiStyle& st = ImGui::GetStyle();
  // Opaque panel background, the same colour as the framebuffer clear (see setPanelBackgrounds).
  st.Colors[ImGuiCol_WindowBg] = ImVec4(kClear[0], kClear[1], kClear[2], 1.0f);
  // Square corners throughout: a rounded frame is a polygon of some twenty triangles plus an
  // antialiased fringe where a square one is two, and llvmpipe pays per triangle (measured with
  // valgrind under Xvfb: 8 % of a frame's instructions with the panels' rounded widgets).
  st.WindowRounding = st.ChildRounding = st.FrameRounding = st.PopupRounding = 0.0f;
  st.ScrollbarRounding = st.GrabRounding = st.TabRounding = 0.0f;
  st.WindowBorderSize = 1.0f;
  ImGui_ImplGlfw_InitForOpenGL(window_, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  imgui_ = true;
  return "";
}

bool Platform::shouldClose() const { return window_ && glfwWindowShouldClose(window_); }

void Platform::beginFrame() {
  glfwPollEvents();
  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
}

void Platform::setPanelBackgrounds(bool drawn) {
  ImGui::GetStyle().Colors[ImGuiCol_WindowBg].w = drawn ? 1.0f : 0.0f;
}

void Platform::render() {
  ImGui::Render();
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  glViewport(0, 0, w, h);
  glClearColor(kClear[0], kClear[1], kClear[2], 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

void Platform::swap() { glfwSwapBuffers(window_); }

void Platform::framebufferSize(int* w, int* h) const { glfwGetFramebufferSize(window_, w, h); }

std::string Platform::screenshot(const std::string& path) const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  std::vector<unsigned char> px(static_cast<std::size_t>(w) * h * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  stbi_flip_vertically_on_write(1);  // OpenGL rows start at the bottom
  if (!stbi_write_png(path.c_str(), w, h, 4, px.data(), w * 4)) return path + ": cannot write PNG";
  return "";
}

void Platform::shutdown() {
  if (imgui_) {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    imgui_ = false;
  }
  if (window_) {
    glfwDestroyWindow(window_);
    window_ = nullptr;
    glfwTerminate();
  }
}

}  // namespace rbui
