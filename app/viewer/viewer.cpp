#include "viewer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <type_traits>
#include <variant>

#include "gl.hpp"
// GLFW after the GL header: it then includes no GL header of its own.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include "ablate/devices/recording.hpp"
#include "gpu_raycaster.hpp"
#include "viewer_ui.hpp"

namespace ablate::viewer {
namespace {

std::string& glfwLastError() {
  static std::string e;
  return e;
}

double nowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

const char* const kLineVertex = R"(#version 430 core
layout(location = 0) in vec2 aPos;
void main() { gl_Position = vec4(aPos, 0.0, 1.0); }
)";
const char* const kLineFragment = R"(#version 430 core
uniform vec3 uColor;
out vec4 fragColor;
void main() { fragColor = vec4(uColor, 1.0); }
)";

Viewer* self(GLFWwindow* w) { return static_cast<Viewer*>(glfwGetWindowUserPointer(w)); }

// A window rectangle (top-left origin, window pixels) as a GL viewport (x, y, w, h) in
// framebuffer pixels, bottom-left origin.
glm::ivec4 viewportOf(GLFWwindow* window, const Rect& r) {
  int winW = 0, winH = 0, fbW = 0, fbH = 0;
  glfwGetWindowSize(window, &winW, &winH);
  glfwGetFramebufferSize(window, &fbW, &fbH);
  const double sx = winW > 0 ? double(fbW) / winW : 1.0, sy = winH > 0 ? double(fbH) / winH : 1.0;
  const int x0 = int(std::lround(r.x * sx)), x1 = int(std::lround((r.x + r.w) * sx));
  const int y0 = int(std::lround(r.y * sy)), y1 = int(std::lround((r.y + r.h) * sy));
  return {x0, fbH - y1, x1 - x0, y1 - y0};
}

void setViewport(GLFWwindow* window, const Rect& r) {
  const glm::ivec4 v = viewportOf(window, r);
  glViewport(v.x, v.y, v.z, v.w);
}

// The default framebuffer's back buffer as drawn so far (row 0 at the top).
render::Image readWindowPixels(int fbW, int fbH) {
  render::Image img(fbW, fbH);
  std::vector<glm::vec4> rows(img.pixels.size());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, fbW, fbH, GL_RGBA, GL_FLOAT, rows.data());
  for (int y = 0; y < fbH; ++y) {
    std::copy_n(rows.begin() + std::ptrdiff_t(y) * fbW, fbW,
                img.pixels.begin() + std::ptrdiff_t(fbH - 1 - y) * fbW);
  }
  return img;
}

}  // namespace

// The mouse/keyboard tool: the UI thread moves it, the simulation polls it.
struct Viewer::KeyboardTool {
  std::mutex mu;
  ToolState pose;
};

namespace {
// Where the mouse/keyboard tool starts: where the scenario's own device starts (the grid's
// centre when that cannot be opened), energy off, at 30 W when the device gives no power.
ToolState keyboardStart(const app::Scenario& s, const Grid& g) {
  ToolState pose;
  try {
    pose = app::makeDevice(s)->poll(0.0).state;
  } catch (const InputError&) {
    pose.tipMm = g.centerMm();
  }
  pose.energyOn = false;
  if (pose.powerW <= 0.0) {
    pose.powerW = 30.0;
  }
  return pose;
}

class KeyboardDevice final : public devices::ToolDevice {
 public:
  explicit KeyboardDevice(std::shared_ptr<Viewer::KeyboardTool> tool) : tool_(std::move(tool)) {}
  devices::DeviceSample poll(double timeS) override {
    devices::DeviceSample s;
    {
      const std::lock_guard lock(tool_->mu);
      s.state = tool_->pose;
    }
    s.state.timeS = timeS;
    s.lastInputS = timeS;  // the keyboard is always live
    return s;
  }
  [[nodiscard]] std::string name() const override { return "mouse and keyboard"; }

 private:
  std::shared_ptr<Viewer::KeyboardTool> tool_;
};
// Initialises GLFW and opens the window, sized by the layout with panels (the 3D image
// viewPx square where the monitor's work area allows), viewPx square without. Throws
// DisplayError (GLFW terminated) when either fails.
GLFWwindow* openWindow(const ViewerOptions& opt, const std::string& title) {
  glfwSetErrorCallback([](int, const char* message) { glfwLastError() = message; });
  if (glfwInit() != GLFW_TRUE) {
    throw DisplayError("cannot open a window (" + glfwLastError() +
                       "); ablate view needs a display, ablate run works without one");
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, opt.visible ? GLFW_TRUE : GLFW_FALSE);
  // With panels: the layout's window, the 3D image viewPx square where the work area allows.
  glm::ivec2 size(opt.viewPx);
  if (opt.ui) {
    glm::ivec2 work(0);
    if (GLFWmonitor* m = glfwGetPrimaryMonitor()) {
      int x = 0, y = 0;
      glfwGetMonitorWorkarea(m, &x, &y, &work.x, &work.y);
    }
    size = initialWindowPx(opt.viewPx, work);
  }
  GLFWwindow* window = glfwCreateWindow(size.x, size.y, title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    const std::string e = glfwLastError();
    glfwTerminate();
    throw DisplayError("cannot create an OpenGL 4.3 core window (" + e + ")");
  }
  if (opt.ui) {
    const glm::ivec2 least = minimumWindowPx();
    glfwSetWindowSizeLimits(window, least.x, least.y, GLFW_DONT_CARE, GLFW_DONT_CARE);
  }
  return window;
}
}  // namespace


Viewer::Viewer(const app::Scenario& scenario, ViewerOptions options)
    : scenario_(scenario), opt_(std::move(options)), ui_(std::make_unique<Ui>()) {
  window_ = openWindow(opt_, "Ablate: " + scenario.name);
  glfwMakeContextCurrent(window_);
  glfwSwapInterval(0);  // frame rate is measured, not capped at the display's
  glfwSetWindowUserPointer(window_, this);
  glfwSetKeyCallback(window_, [](GLFWwindow* win, int key, int, int action, int mods) {
    self(win)->onKey(key, action, mods);
  });
  glfwSetScrollCallback(window_, [](GLFWwindow* win, double dx, double dy) { self(win)->onScroll(dx, dy); });
  glfwSetMouseButtonCallback(window_, [](GLFWwindow* win, int b, int a, int m) {
    self(win)->onMouseButton(b, a, m);
  });
  glfwSetCursorPosCallback(window_, [](GLFWwindow* win, double x, double y) { self(win)->onCursor(x, y); });

  try {
    app::SessionOptions so;
    so.threads = opt_.threads;
    so.durationS = opt_.durationS;
    so.device = std::move(opt_.device);
    if (!so.device && !opt_.replay && opt_.keyboardTool) {
      keyboard_ = std::make_shared<KeyboardTool>();
      so.device = std::make_unique<KeyboardDevice>(keyboard_);
    }
    so.replay = opt_.replay;
    so.recordTo = opt_.recordTo;
    setup_ = std::make_unique<app::Session>(scenario_, std::move(so));
    if (keyboard_) {
      keyboard_->pose = keyboardStart(scenario_, setup_->scenarioCase().ct.grid());
    }
    const app::Case& c = setup_->scenarioCase();
    const Grid& g = c.ct.grid();
    const glm::dvec3 extentMm = glm::dvec3(g.size) * g.spacingMm;
    sliceMm_ = {glm::dvec2(extentMm.x, extentMm.y), glm::dvec2(extentMm.x, extentMm.z),
                glm::dvec2(extentMm.y, extentMm.z)};  // axial, coronal, sagittal
    camera_ = app::scenarioCamera(scenario_, g);
    homeCamera_ = camera_;
    settings_ = setup_->renderSettings(opt_.viewPx, opt_.viewPx);
    overlays_ = setup_->overlays();
    const render::TransferFunction tf = app::scenarioTransfer(scenario_);
    gpu_ = std::make_unique<GpuRaycaster>(c.ct, c.classes, c.rules.table);
    gpu_->setTransferFunction(tf);
    ui_->edit = tf;

    LiveOptions lo;
    lo.speed = opt_.speed;
    lo.slices = opt_.ui;
    session_ = std::make_unique<LiveSession>(*setup_, lo, tf);
    ui_->beam = session_->beam();

    ui_->lineProgram = linkProgram(kLineVertex, kLineFragment);
    glGenVertexArrays(1, &ui_->lineVao);
    glGenBuffers(1, &ui_->lineVbo);
    if (opt_.ui) {
      IMGUI_CHECKVERSION();
      ImGui::CreateContext();
      ImGui::GetIO().IniFilename = nullptr;
      ImGui::StyleColorsDark();
      // Installed after ours: ImGui's callbacks chain to the viewer's.
      ImGui_ImplGlfw_InitForOpenGL(window_, true);
      ImGui_ImplOpenGL3_Init("#version 430 core");
      glGenTextures(3, ui_->sliceTex.data());
      glGenTextures(1, &ui_->marginTex);
    }
  } catch (...) {
    session_.reset();
    gpu_.reset();
    setup_.reset();
    glfwDestroyWindow(window_);
    glfwTerminate();
    throw;
  }
}

Viewer::~Viewer() {
  // The live session first: its thread stops after the step in progress; then the set-up,
  // whose recorder closes with every line flushed.
  session_.reset();
  setup_.reset();
  if (opt_.ui) {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glDeleteTextures(3, ui_->sliceTex.data());
    glDeleteTextures(1, &ui_->marginTex);
  }
  glDeleteBuffers(1, &ui_->lineVbo);
  glDeleteVertexArrays(1, &ui_->lineVao);
  glDeleteProgram(ui_->lineProgram);
  gpu_.reset();
  glfwDestroyWindow(window_);
  glfwTerminate();
}

const render::TransferFunction& Viewer::transferFunction() const { return gpu_->transferFunction(); }
render::Image Viewer::readVolumeView() const { return gpu_->readBack(); }
std::uint64_t Viewer::bricksUploaded() const { return gpu_->bricksUploaded(); }

void Viewer::applyTransfer(const render::TransferFunction& tf) {
  const bool baseline = tf.baselineOverHu != gpu_->transferFunction().baselineOverHu;
  gpu_->setTransferFunction(tf);  // validates first
  if (baseline) {
    session_->setBaseline(tf);
  }
  ui_->edit = tf;
}

void Viewer::onKey(int key, int action, int mods) {
  if (opt_.ui && ImGui::GetCurrentContext() != nullptr && ImGui::GetIO().WantCaptureKeyboard) {
    return;
  }
  const bool press = action == GLFW_PRESS || action == GLFW_REPEAT;
  if (press && (key == GLFW_KEY_LEFT_BRACKET || key == GLFW_KEY_RIGHT_BRACKET)) {
    // Shift the opacity ramp along the density: the surface moves in or out.
    render::TransferFunction tf = gpu_->transferFunction();
    const double d = key == GLFW_KEY_RIGHT_BRACKET ? 0.05 : -0.05;
    const double lo = tf.opacityOverDensity.front().x + d;
    const double hi = tf.opacityOverDensity.back().x + d;
    if (lo >= 0.0 && hi <= 1.0) {
      for (auto& p : tf.opacityOverDensity) {
        p.x += d;
      }
      applyTransfer(tf);
    }
    return;
  }
  if (action == GLFW_PRESS && key == GLFW_KEY_P) {
    ui_->paused = !ui_->paused;
    session_->setPaused(ui_->paused);
    return;
  }
  if (action == GLFW_PRESS && key == GLFW_KEY_C) {
    (void)setup_->requestScan();  // a control scan at the next step (recorded); needle only
    return;
  }
  if (action == GLFW_PRESS && key == GLFW_KEY_ESCAPE) {
    glfwSetWindowShouldClose(window_, GLFW_TRUE);
    return;
  }
  if (action == GLFW_PRESS && key == GLFW_KEY_F) {
    focusView();
    return;
  }
  if (action == GLFW_PRESS && key == GLFW_KEY_R) {
    camera_ = homeCamera_;  // the scenario's view again
    return;
  }
  if (!keyboard_) {
    return;
  }
  const std::lock_guard lock(keyboard_->mu);
  ToolState& p = keyboard_->pose;
  if (key == GLFW_KEY_SPACE) {
    if (action == GLFW_PRESS) {
      p.energyOn = true;  // energy while held
    }
    if (action == GLFW_RELEASE) {
      p.energyOn = false;
    }
    return;
  }
  if (!press) {
    return;
  }
  const double stepMm = (mods & GLFW_MOD_SHIFT) != 0 ? 5.0 : 1.0;
  const double turn = glm::radians(5.0);
  switch (key) {
    case GLFW_KEY_A: p.tipMm.x -= stepMm; break;
    case GLFW_KEY_D: p.tipMm.x += stepMm; break;
    case GLFW_KEY_W: p.tipMm.y -= stepMm; break;
    case GLFW_KEY_S: p.tipMm.y += stepMm; break;
    case GLFW_KEY_Q: p.tipMm.z += stepMm; break;
    case GLFW_KEY_E: p.tipMm.z -= stepMm; break;
    case GLFW_KEY_UP: p.orientation = glm::angleAxis(turn, glm::dvec3(1, 0, 0)) * p.orientation; break;
    case GLFW_KEY_DOWN: p.orientation = glm::angleAxis(-turn, glm::dvec3(1, 0, 0)) * p.orientation; break;
    case GLFW_KEY_LEFT: p.orientation = glm::angleAxis(turn, glm::dvec3(0, 1, 0)) * p.orientation; break;
    case GLFW_KEY_RIGHT: p.orientation = glm::angleAxis(-turn, glm::dvec3(0, 1, 0)) * p.orientation; break;
    case GLFW_KEY_EQUAL: p.powerW += 5.0; break;
    case GLFW_KEY_MINUS: p.powerW = std::max(0.0, p.powerW - 5.0); break;
    default: break;
  }
}

void Viewer::focusView() {
  const render::Cutaway box = session_->status().cutaway;
  if (box.kind != render::CutawayKind::Box) {
    return;  // nothing to close in on (the paper's scenes, or a plane cut)
  }
  camera_ = app::focusCamera(camera_, box, setup_->scenarioCase().ct.grid());
}

void Viewer::zoom(double factor) {
  // Towards the target (perspective) or a smaller view (orthographic); never through it.
  if (camera_.projection == render::Projection::Orthographic) {
    camera_.heightMm = std::max(1.0, camera_.heightMm * factor);
    return;
  }
  const glm::dvec3 v = camera_.eyeMm - camera_.targetMm;
  const double d = std::max(1.0, glm::length(v) * factor);
  camera_.eyeMm = camera_.targetMm + glm::normalize(v) * d;
}

void Viewer::onScroll(double /*dx*/, double dy) {
  if (opt_.ui && ImGui::GetCurrentContext() != nullptr && ImGui::GetIO().WantCaptureMouse) {
    return;
  }
  // With Ctrl the wheel zooms the 3D view, 1.2× a notch.
  if (glfwGetKey(window_, GLFW_KEY_LEFT_CONTROL) == GLFW_PRESS ||
      glfwGetKey(window_, GLFW_KEY_RIGHT_CONTROL) == GLFW_PRESS) {
    zoom(std::pow(1.2, -dy));
    return;
  }
  // The wheel scales the opacity curve: tissue turns more or less transparent.
  render::TransferFunction tf = gpu_->transferFunction();
  const double k = std::pow(1.25, dy);
  for (auto& p : tf.opacityOverDensity) {
    p.y = std::clamp(p.y * k, 0.0, 1.0);
  }
  applyTransfer(tf);
}

void Viewer::onMouseButton(int button, int action, int /*mods*/) {
  if (button == GLFW_MOUSE_BUTTON_LEFT && action == GLFW_RELEASE) {
    dragging_ = false;  // ends a drag wherever the button comes up
    activeSplitter_ = -1;
    return;
  }
  if (opt_.ui && ImGui::GetCurrentContext() != nullptr && ImGui::GetIO().WantCaptureMouse) {
    return;
  }
  if (button == GLFW_MOUSE_BUTTON_LEFT && action == GLFW_PRESS) {
    // Where the cursor callback last put the pointer (GLFW reports a move before a press).
    dragX_ = cursor_.x;
    dragY_ = cursor_.y;
    const glm::dvec2 at = cursor_;
    activeSplitter_ = opt_.ui ? splitterAt(layout_, at) : -1;
    // A press on a splitter drags it; one in the 3D view's region orbits the camera.
    dragging_ = activeSplitter_ < 0 && (!opt_.ui || layout_.view3d.area.contains(at.x, at.y));
  }
}

void Viewer::onCursor(double x, double y) {
  cursor_ = {x, y};
  if (activeSplitter_ >= 0) {
    int w = 0, h = 0;
    glfwGetWindowSize(window_, &w, &h);
    splits_ = dragSplitter(splits_, Splitter(activeSplitter_), {x, y}, {w, h});
    return;
  }
  if (!dragging_) {
    return;
  }
  // Left drag orbits the camera about its target.
  const double dx = x - dragX_, dy = y - dragY_;
  dragX_ = x;
  dragY_ = y;
  const glm::dvec3 up = glm::normalize(camera_.up);
  glm::dvec3 v = camera_.eyeMm - camera_.targetMm;
  v = glm::angleAxis(-dx * 0.01, up) * v;
  const glm::dvec3 right = glm::normalize(glm::cross(-v, up));
  const glm::dvec3 v2 = glm::angleAxis(-dy * 0.01, right) * v;
  if (std::abs(glm::dot(glm::normalize(v2), up)) < 0.98) {
    v = v2;
  }
  camera_.eyeMm = camera_.targetMm + v;
}

void Viewer::updateCutaway() {
  const LiveStatus st = session_->status();
  overlays_.cutaway = st.cutaway;
  if (overlays_.cutaway.kind == render::CutawayKind::Plane) {
    app::faceCamera(overlays_.cutaway, camera_,
                    st.steps > 0 ? std::optional<ToolState>(st.tool) : std::nullopt);
  }
}

void Viewer::drawTool() {
  const LiveStatus st = session_->status();
  const ToolState& tool = st.tool;
  const glm::dvec3 forward = glm::normalize(camera_.targetMm - camera_.eyeMm);
  const glm::dvec3 right = glm::normalize(glm::cross(forward, camera_.up));
  const glm::dvec3 upv = glm::cross(right, forward);
  const double halfH = camera_.projection == render::Projection::Orthographic
                           ? 0.5 * camera_.heightMm
                           : std::tan(0.5 * glm::radians(camera_.fovDeg));
  const auto ndc = [&](const glm::dvec3& p, glm::vec2& out) {
    const glm::dvec3 v = p - camera_.eyeMm;
    double z = glm::dot(v, forward);
    double u = glm::dot(v, right), w = glm::dot(v, upv);
    if (camera_.projection != render::Projection::Orthographic) {
      if (z <= 1e-6) {
        return false;
      }
      u /= z;
      w /= z;
    }
    out = glm::vec2(float(u / halfH), float(w / halfH));  // square view
    return true;
  };
  const glm::dvec3 dir = glm::normalize(tool.direction());
  // With a needle track the shaft is drawn from its skin entry to the tip: the track in 3D.
  const double shaftMm = st.needle && st.needle->entryMm
                             ? glm::length(tool.tipMm - *st.needle->entryMm)
                             : overlays_.shaftLengthMm;
  std::array<glm::vec2, 4> pts{};
  const bool ok = ndc(tool.tipMm - dir * shaftMm, pts[0]) && ndc(tool.tipMm, pts[1]) &&
                  ndc(tool.tipMm, pts[2]) && ndc(tool.tipMm + dir * overlays_.beamLengthMm, pts[3]);
  if (!ok) {
    return;
  }
  setViewport(window_, volumeRect());
  glUseProgram(ui_->lineProgram);
  glBindVertexArray(ui_->lineVao);
  glBindBuffer(GL_ARRAY_BUFFER, ui_->lineVbo);
  glBufferData(GL_ARRAY_BUFFER, sizeof(pts), pts.data(), GL_STREAM_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
  const GLint color = glGetUniformLocation(ui_->lineProgram, "uColor");
  glUniform3fv(color, 1, &overlays_.toolColor.x);
  glDrawArrays(GL_LINES, 0, 2);
  const glm::vec3 beam = st.energyOn ? glm::vec3(1.0F, 0.4F, 0.1F) : overlays_.beamColor;
  glUniform3fv(color, 1, &beam.x);
  glDrawArrays(GL_LINES, 2, 2);
  glBindVertexArray(0);
  glUseProgram(0);
}

Rect Viewer::volumeRect() const {
  return opt_.ui ? layout_.view3d.image : Rect{0, 0, opt_.viewPx, opt_.viewPx};
}

void Viewer::updateLayout() {
  int w = 0, h = 0;
  glfwGetWindowSize(window_, &w, &h);
  layout_ = computeLayout({w, h}, splits_, sliceMm_);
}

void Viewer::drawVolumeView() {
  // The ray caster's viewPx² image, scaled into the 3D view's square (GL rows run bottom-up).
  const Rect r = volumeRect();
  const glm::ivec4 v = viewportOf(window_, r);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, gpu_->framebuffer());
  glBlitFramebuffer(0, 0, opt_.viewPx, opt_.viewPx, v.x, v.y, v.x + v.z, v.y + v.w,
                    GL_COLOR_BUFFER_BIT, v.z == opt_.viewPx && v.w == opt_.viewPx ? GL_NEAREST : GL_LINEAR);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  drawTool();
}

bool Viewer::frame() {
  glfwMakeContextCurrent(window_);
  glfwPollEvents();
  if (glfwWindowShouldClose(window_) == GLFW_TRUE) {
    return false;
  }
  updateLayout();
  gpu_->uploadBricks(session_->takeBricks());
  // CT-guided: the trainee sees the control scans' slices only; the 3D view is off.
  const bool view3d = scenario_.render.guidance != app::Guidance::Ct;
  if (view3d) {
    updateCutaway();
    gpu_->render(camera_, settings_, overlays_);
  }
  int fbW = 0, fbH = 0;
  glfwGetFramebufferSize(window_, &fbW, &fbH);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glViewport(0, 0, fbW, fbH);
  glClearColor(0.08F, 0.08F, 0.1F, 1.0F);
  glClear(GL_COLOR_BUFFER_BIT);
  if (view3d) {
    drawVolumeView();
  }
  if (opt_.ui) {
    drawUi();
  }
  if (capture_ != nullptr) {
    *capture_ = readWindowPixels(fbW, fbH);
  }
  glfwSwapBuffers(window_);
  const double t = nowS();
  if (lastFrameS_ >= 0.0) {
    const double ms = (t - lastFrameS_) * 1000.0;
    times_.meanMs = (times_.meanMs * double(times_.frames) + ms) / double(times_.frames + 1);
    times_.maxMs = std::max(times_.maxMs, ms);
    ++times_.frames;
    if (!session_->status().runWallS) {
      times_.framesWhileStepping = times_.frames;
      times_.meanMsWhileStepping = times_.meanMs;
    }
  }
  lastFrameS_ = t;
  return true;
}

render::Image Viewer::captureWindow() {
  render::Image img;
  capture_ = &img;
  const bool drawn = frame();
  capture_ = nullptr;
  if (!drawn) {
    return {};
  }
  return img;
}

void Viewer::run(std::optional<std::uint64_t> maxFrames) {
  std::uint64_t n = 0;
  while ((!maxFrames || n < *maxFrames) && frame()) {
    ++n;
  }
}

}  // namespace ablate::viewer
