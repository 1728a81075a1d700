#include "gl_lines.hpp"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>

#include <fstream>
#include <sstream>
#include <vector>

namespace rbui {

namespace {

struct Batch {
  GLint first;
  GLsizei count;
  ImU32 col;
  ImVec4 clip;
  GLenum mode;  // GL_LINE_STRIP, GL_LINES, or 0: an opaque fill of the clip rectangle
};

struct LinesState {
  bool ready = false;
  GLuint program = 0, vao = 0, vbo = 0;
  GLint u_projection = -1, u_color = -1;
  std::vector<float> vertices;  // x, y pairs for this frame
  std::vector<Batch> batches;   // stable storage: callbacks point into it
  bool uploaded = false;
};
LinesState g;

std::string readFile(const std::string& path, bool* ok) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  *ok = static_cast<bool>(f);
  return ss.str();
}

GLuint compile(GLenum type, const std::string& src, std::string* err) {
  const GLuint s = glCreateShader(type);
  const char* p = src.c_str();
  glShaderSource(s, 1, &p, nullptr);
  glCompileShader(s);
  GLint okc = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &okc);
  if (!okc) {
    char log[512];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    *err = log;
  }
  return s;
}

void drawBatch(const ImDrawList*, const ImDrawCmd* cmd) {
  const Batch& b = g.batches[reinterpret_cast<std::size_t>(cmd->UserCallbackData)];
  // Save what the ImGui OpenGL3 backend has bound, draw, restore.
  GLint prog = 0, vao = 0, abuf = 0;
  glGetIntegerv(GL_CURRENT_PROGRAM, &prog);
  glGetIntegerv(GL_VERTEX_ARRAY_BINDING, &vao);
  glGetIntegerv(GL_ARRAY_BUFFER_BINDING, &abuf);
  GLint scissor[4];
  glGetIntegerv(GL_SCISSOR_BOX, scissor);
  const ImGuiIO& io = ImGui::GetIO();
  const ImVec2 dp = ImGui::GetDrawData()->DisplayPos, ds = ImGui::GetDrawData()->DisplaySize;
  const ImVec2 fs = io.DisplayFramebufferScale;
  const int fb_h = static_cast<int>(ds.y * fs.y);
  // As the ImGui backend sets its scissor (truncating).
  glScissor(static_cast<int>((b.clip.x - dp.x) * fs.x), static_cast<int>(fb_h - (b.clip.w - dp.y) * fs.y),
            static_cast<int>((b.clip.z - b.clip.x) * fs.x), static_cast<int>((b.clip.w - b.clip.y) * fs.y));
  if (b.mode == 0) {
    // An opaque fill as a scissored clear: no shader, no blending, no vertices.
    GLfloat clear[4];
    glGetFloatv(GL_COLOR_CLEAR_VALUE, clear);
    const ImVec4 c = ImGui::ColorConvertU32ToFloat4(b.col);
    glClearColor(c.x, c.y, c.z, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    glClearColor(clear[0], clear[1], clear[2], clear[3]);
    glScissor(scissor[0], scissor[1], scissor[2], scissor[3]);
    return;
  }
  glUseProgram(g.program);
  const float L = dp.x, R = dp.x + ds.x, T = dp.y, B = dp.y + ds.y;
  const float ortho[16] = {2.0f / (R - L), 0, 0, 0, 0, 2.0f / (T - B), 0, 0, 0, 0, -1, 0,
                           (R + L) / (L - R), (T + B) / (B - T), 0, 1};
  glUniformMatrix4fv(g.u_projection, 1, GL_FALSE, ortho);
  const ImVec4 c = ImGui::ColorConvertU32ToFloat4(b.col);
  glUniform4f(g.u_color, c.x, c.y, c.z, c.w);
  glBindVertexArray(g.vao);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  if (!g.uploaded) {
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(g.vertices.size() * sizeof(float)), g.vertices.data(),
                 GL_STREAM_DRAW);
    g.uploaded = true;
  }
  // GL lines are aliased, so an opaque colour needs no blending: llvmpipe then writes each
  // fragment without reading the framebuffer back.
  const bool opaque = (b.col & IM_COL32_A_MASK) == IM_COL32_A_MASK;
  if (opaque) glDisable(GL_BLEND);
  glDrawArrays(b.mode, b.first, b.count);
  if (opaque) glEnable(GL_BLEND);  // the ImGui backend draws with blending on
  glUseProgram(static_cast<GLuint>(prog));
  glBindVertexArray(static_cast<GLuint>(vao));
  glBindBuffer(GL_ARRAY_BUFFER, static_cast<GLuint>(abuf));
  glScissor(scissor[0], scissor[1], scissor[2], scissor[3]);
}

}  // namespace

std::string glLinesInit(const std::string& assets_dir) {
  bool ok_v = false, ok_f = false;
  const std::string vs = readFile(assets_dir + "/shaders/lines.vert", &ok_v);
  const std::string fs = readFile(assets_dir + "/shaders/lines.frag", &ok_f);
  if (!ok_v || !ok_f) return "cannot read " + assets_dir + "/shaders/lines.{vert,frag}";
  std::string err;
  const GLuint v = compile(GL_VERTEX_SHADER, vs, &err), f = compile(GL_FRAGMENT_SHADER, fs, &err);
  if (!err.empty()) return "line shader: " + err;
  g.program = glCreateProgram();
  glAttachShader(g.program, v);
  glAttachShader(g.program, f);
  glLinkProgram(g.program);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint linked = 0;
  glGetProgramiv(g.program, GL_LINK_STATUS, &linked);
  if (!linked) return "line shader: link failed";
  g.u_projection = glGetUniformLocation(g.program, "u_projection");
  g.u_color = glGetUniformLocation(g.program, "u_color");
  glGenVertexArrays(1, &g.vao);
  glGenBuffers(1, &g.vbo);
  glBindVertexArray(g.vao);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
  glBindVertexArray(0);
  g.vertices.reserve(1 << 18);
  g.batches.reserve(1 << 10);
  g.ready = true;
  return "";
}

void glLinesShutdown() {
  if (!g.ready) return;
  glDeleteBuffers(1, &g.vbo);
  glDeleteVertexArrays(1, &g.vao);
  glDeleteProgram(g.program);
  g = LinesState{};
}

void glLinesNewFrame() {
  g.vertices.clear();
  g.batches.clear();
  g.uploaded = false;
}

namespace {
void addBatch(ImDrawList* dl, const ImVec2* pts, int n, ImU32 col, const ImVec4& clip, GLenum mode) {
  g.batches.push_back(Batch{static_cast<GLint>(g.vertices.size() / 2), static_cast<GLsizei>(n), col, clip, mode});
  for (int i = 0; i < n; ++i) {
    g.vertices.push_back(pts[i].x);
    g.vertices.push_back(pts[i].y);
  }
  dl->AddCallback(drawBatch, reinterpret_cast<void*>(g.batches.size() - 1));
}
}  // namespace

bool glLinesAdd(ImDrawList* dl, const ImVec2* pts, int n, ImU32 col, const ImVec4& clip, bool segments) {
  if (!g.ready || n < 2) return false;
  addBatch(dl, pts, n, col, clip, segments ? GL_LINES : GL_LINE_STRIP);
  return true;
}

bool glFillRect(ImDrawList* dl, const ImVec2& min, const ImVec2& max, ImU32 col) {
  if (!g.ready) return false;
  const ImVec2 cmin = dl->GetClipRectMin(), cmax = dl->GetClipRectMax();
  const ImVec4 r(std::max(min.x, cmin.x), std::max(min.y, cmin.y), std::min(max.x, cmax.x), std::min(max.y, cmax.y));
  if (r.z <= r.x || r.w <= r.y) return true;  // clipped away
  addBatch(dl, nullptr, 0, col, r, 0);
  return true;
}

}  // namespace rbui
