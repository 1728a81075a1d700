#pragma once
// Batched 1-pixel line strips and opaque fills drawn with OpenGL from inside an ImDrawList
// callback. The plot widget uses them for its traces and pane backgrounds: a software rasteriser
// (Mesa llvmpipe under Xvfb) draws GL lines several times faster than Dear ImGui's thin
// triangles, and a scissored clear faster than its blended, textured fills. Without a GL context (unit tests)
// addLines() returns false and the caller draws with ImDrawList instead.
#include <imgui.h>

#include <string>

namespace rbui {

/// Compile the shaders under <assets>/shaders. Returns "" or why the fast path is off.
std::string glLinesInit(const std::string& assets_dir);
void glLinesShutdown();
/// Forget last frame's vertices (call once per frame before drawing).
void glLinesNewFrame();
/// Queue a strip (or, with segments = true, independent segments from point pairs) in colour
/// `col`, clipped to `clip` (screen pixels). False if the GL path is not available.
bool glLinesAdd(ImDrawList* dl, const ImVec2* pts, int n, ImU32 col, const ImVec4& clip, bool segments = false);
/// Queue an opaque rectangle [min, max] (screen pixels, clipped to the draw list's current clip
/// rectangle) in colour `col`, drawn as a scissored clear: for large fills such as plot
/// backgrounds, which llvmpipe draws far faster this way than as blended, textured ImGui
/// triangles. The caller composites a translucent colour over what lies beneath first (its alpha
/// is ignored). False if the GL path is not available.
bool glFillRect(ImDrawList* dl, const ImVec2& min, const ImVec2& max, ImU32 col);

}  // namespace rbui
