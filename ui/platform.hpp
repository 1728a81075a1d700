#pragma once
// Platform layer: GLFW window, OpenGL 3.3 core context, Dear ImGui with its GLFW and OpenGL3
// backends, and screenshots (glReadPixels + stb_image_write). Nothing above it touches GLFW/GL.
#include <string>

struct GLFWwindow;

namespace rbui {

/// "" if path holds a TrueType font that stb_truetype (Dear ImGui's rasteriser) can open, else a
/// short reason. Checks the table directory against the file size first: stb_truetype does no
/// range checking and Dear ImGui asserts on a font it cannot open.
std::string checkTrueTypeFont(const std::string& path);

struct PlatformOptions {
  int width = 1600;
  int height = 1000;
  bool visible = true;       ///< false: an off-screen window (scripted runs under Xvfb)
  bool vsync = true;         ///< wait for the display refresh (off for scripted and timed runs)
  std::string ini_path;      ///< ImGui layout file ("" = no persistence)
  std::string font_path;     ///< TTF to load ("" = ImGui's built-in font)
  float font_px = 15.0f;
};

class Platform {
 public:
  ~Platform();
  /// Returns "" or a one-line reason (no display, no OpenGL 3.3, ...).
  std::string init(const PlatformOptions& o);
  bool shouldClose() const;
  /// Poll events and start an ImGui frame.
  void beginFrame();
  /// Render ImGui into the back buffer; swap unless a screenshot of this frame is wanted first.
  void render();
  /// Whether panels draw their own background. Under a software rasteriser (Mesa llvmpipe) the
  /// blended full-window fills are a quarter of the frame; when the panels tile the window the
  /// framebuffer clear already paints that colour, so the fills can be left out (App decides).
  void setPanelBackgrounds(bool drawn);
  void swap();
  /// Write the back buffer (the frame just rendered) as PNG. Returns "" or the reason.
  std::string screenshot(const std::string& png_path) const;
  void framebufferSize(int* w, int* h) const;
  void shutdown();
  GLFWwindow* window() const { return window_; }

 private:
  GLFWwindow* window_ = nullptr;
  bool imgui_ = false;
  std::string ini_path_;
};

}  // namespace rbui
