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

namespace ablate::viewer {
namespace {

std::string& glfwLastError() {
  static std::string e;
  return e;
}

double nowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

const char* statusName(devices::DeviceStatus s) {
  switch (s) {
    case devices::DeviceStatus::Ok: return "ok";
    case devices::DeviceStatus::Timeout: return "stale (timed out)";
    case devices::DeviceStatus::Disconnected: return "disconnected";
    case devices::DeviceStatus::Ended: return "ended";
  }
  return "?";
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

}  // namespace

// The mouse/keyboard tool: the UI thread moves it, the simulation polls it.
struct Viewer::KeyboardTool {
  std::mutex mu;
  ToolState pose;
};

namespace {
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
}  // namespace

struct Viewer::Ui {
  render::TransferFunction edit;  // the panel's working copy
  std::string transferError;
  BeamSpec beam;
  std::string beamError;
  std::string tissueError;
  std::array<GLuint, 3> sliceTex{};
  std::array<glm::ivec2, 3> sliceSize{};
  std::uint64_t slicesSeen = 0;
  GLuint lineProgram = 0, lineVao = 0, lineVbo = 0;
  bool paused = false;
};

Viewer::Viewer(const app::Scenario& scenario, ViewerOptions options)
    : scenario_(scenario), opt_(std::move(options)), ui_(std::make_unique<Ui>()) {
  glfwSetErrorCallback([](int, const char* message) { glfwLastError() = message; });
  if (glfwInit() != GLFW_TRUE) {
    throw DisplayError("cannot open a window (" + glfwLastError() +
                       "); ablate view needs a display, ablate run works without one");
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, opt_.visible ? GLFW_TRUE : GLFW_FALSE);
  const int w = opt_.viewPx + (opt_.ui ? 420 : 0);
  const int h = opt_.ui ? std::max(opt_.viewPx, 760) : opt_.viewPx;
  window_ = glfwCreateWindow(w, h, ("Ablate: " + scenario.name).c_str(), nullptr, nullptr);
  if (window_ == nullptr) {
    const std::string e = glfwLastError();
    glfwTerminate();
    throw DisplayError("cannot create an OpenGL 4.3 core window (" + e + ")");
  }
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
    case_ = app::loadCase(scenario_);
    camera_ = app::scenarioCamera(scenario_, case_.ct.grid());
    settings_.widthPx = settings_.heightPx = opt_.viewPx;
    settings_.gradientMix = scenario_.render.gradientMix;
    settings_.charring = scenario_.render.charring;
    overlays_.tumourClass = case_.tumourClass;
    const render::TransferFunction tf = scenario_.render.transfer == "opaque"
                                            ? render::TransferFunction::opaqueSurface()
                                            : render::TransferFunction::semiTransparent();
    gpu_ = std::make_unique<GpuRaycaster>(case_.ct, case_.classes, case_.rules.table);
    gpu_->setTransferFunction(tf);
    ui_->edit = tf;

    std::unique_ptr<devices::ToolDevice> dev;
    LiveOptions lo;
    if (opt_.device) {
      dev = std::move(opt_.device);
    } else if (opt_.replay) {
      devices::Recording rec = devices::readRecording(*opt_.replay);
      lo.tissueEdits = rec.tissueEdits;  // the replay repeats the recorded tissue edits
      dev = std::make_unique<devices::ReplayDevice>(std::move(rec));
    } else if (opt_.keyboardTool) {
      keyboard_ = std::make_shared<KeyboardTool>();
      // Start where the scenario's own device starts, energy off.
      try {
        keyboard_->pose = app::makeDevice(scenario_)->poll(0.0).state;
      } catch (const InputError&) {
        keyboard_->pose.tipMm = case_.ct.grid().centerMm();
      }
      keyboard_->pose.energyOn = false;
      if (keyboard_->pose.powerW <= 0.0) {
        keyboard_->pose.powerW = 30.0;
      }
      dev = std::make_unique<KeyboardDevice>(keyboard_);
    } else {
      lo.tissueEdits = app::recordedTissueEdits(scenario_);
      dev = app::makeDevice(scenario_);
    }
    if (opt_.recordTo) {
      auto rec = std::make_unique<devices::RecordingDevice>(std::move(dev), *opt_.recordTo);
      lo.recorder = rec.get();  // owned by the session with the device it wraps
      dev = std::move(rec);
    }
    lo.threads = opt_.threads;
    lo.durationS = opt_.durationS;
    lo.speed = opt_.speed;
    lo.slices = opt_.ui;
    session_ = std::make_unique<LiveSession>(scenario_, case_, std::move(dev), lo, tf);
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
    }
  } catch (...) {
    session_.reset();
    gpu_.reset();
    glfwDestroyWindow(window_);
    glfwTerminate();
    throw;
  }
}

Viewer::~Viewer() {
  // The session first: its thread stops after the step in progress and the recorder closes
  // with every line flushed.
  session_.reset();
  if (opt_.ui) {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glDeleteTextures(3, ui_->sliceTex.data());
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
  if (action == GLFW_PRESS && key == GLFW_KEY_ESCAPE) {
    glfwSetWindowShouldClose(window_, GLFW_TRUE);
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

void Viewer::onScroll(double /*dx*/, double dy) {
  if (opt_.ui && ImGui::GetCurrentContext() != nullptr && ImGui::GetIO().WantCaptureMouse) {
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
  if (opt_.ui && ImGui::GetCurrentContext() != nullptr && ImGui::GetIO().WantCaptureMouse) {
    return;
  }
  if (button == GLFW_MOUSE_BUTTON_LEFT) {
    dragging_ = action == GLFW_PRESS;
    glfwGetCursorPos(window_, &dragX_, &dragY_);
  }
}

void Viewer::onCursor(double x, double y) {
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
  std::array<glm::vec2, 4> pts{};
  const bool ok = ndc(tool.tipMm - dir * overlays_.shaftLengthMm, pts[0]) && ndc(tool.tipMm, pts[1]) &&
                  ndc(tool.tipMm, pts[2]) && ndc(tool.tipMm + dir * overlays_.beamLengthMm, pts[3]);
  if (!ok) {
    return;
  }
  int fbW = 0, fbH = 0;
  glfwGetFramebufferSize(window_, &fbW, &fbH);
  glViewport(0, fbH - opt_.viewPx, opt_.viewPx, opt_.viewPx);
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

void Viewer::drawUi() {
  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  const LiveStatus st = session_->status();
  const float panelX = float(opt_.viewPx) + 4.0F;
  ImGui::SetNextWindowPos(ImVec2(panelX, 4.0F), ImGuiCond_Once);
  ImGui::SetNextWindowSize(ImVec2(410.0F, 740.0F), ImGuiCond_Once);
  ImGui::Begin("Ablate");
  ImGui::Text("%s", scenario_.name.c_str());
  ImGui::Text("t = %.1f / %.1f s (step %lld of %lld)%s", st.timeS, double(st.stepsTotal) * scenario_.dtS,
              static_cast<long long>(st.steps), static_cast<long long>(st.stepsTotal),
              st.finished ? "  finished" : "");
  ImGui::ProgressBar(st.stepsTotal > 0 ? float(st.steps) / float(st.stepsTotal) : 0.0F);
  if (ImGui::Button(ui_->paused ? "Resume (P)" : "Pause (P)")) {
    ui_->paused = !ui_->paused;
    session_->setPaused(ui_->paused);
  }
  ImGui::SameLine();
  if (ImGui::Button("Score now")) {
    session_->requestScore();
  }
  ImGui::Text("%.1f frames/s (%.1f ms mean)", times_.meanMs > 0 ? 1000.0 / times_.meanMs : 0.0, times_.meanMs);

  if (ImGui::CollapsingHeader("Score", ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::Text("coverage        %.1f %%", st.coverage * 100.0);
    ImGui::Text("tumour ablated  %.3f mL", st.tumourAblatedMl);
    ImGui::Text("healthy ablated %.3f mL", st.healthyAblatedMl);
    ImGui::Text("energy          %.1f J delivered, %.1f J absorbed", st.emittedJ, st.absorbedJ);
    if (st.score) {
      const auto& m = (*st.score)["minMarginMm"];
      if (m.is_number()) {
        ImGui::Text("minimal margin  %+.1f mm (at t = %.1f s)", m.get<double>(), st.scoreAtS);
      } else {
        ImGui::Text("minimal margin  n/a (at t = %.1f s)", st.scoreAtS);
      }
    } else {
      ImGui::TextDisabled("minimal margin: press Score now");
    }
  }
  if (ImGui::CollapsingHeader("Device", ImGuiTreeNodeFlags_DefaultOpen)) {
    const bool connected = st.deviceStatus != devices::DeviceStatus::Disconnected;
    ImGui::Text("%s", st.deviceName.c_str());
    ImGui::Text("connected %s   armed %s   energy %s   stale %s", connected ? "yes" : "no",
                connected && st.deviceStatus == devices::DeviceStatus::Ok ? "yes" : "no",
                st.energyOn ? "ON" : "off", st.deviceStatus == devices::DeviceStatus::Timeout ? "yes" : "no");
    ImGui::Text("status %s, %.0f W, tip (%.1f, %.1f, %.1f) mm", statusName(st.deviceStatus), st.tool.powerW,
                st.tool.tipMm.x, st.tool.tipMm.y, st.tool.tipMm.z);
    if (opt_.recordTo) {
      ImGui::Text("recording to %s", opt_.recordTo->string().c_str());
    }
    if (opt_.replay) {
      ImGui::Text("replaying %s", opt_.replay->string().c_str());
    }
    for (const std::string& e : st.events) {
      ImGui::TextWrapped("%s", e.c_str());
    }
  }
  if (ImGui::CollapsingHeader("Transfer functions", ImGuiTreeNodeFlags_DefaultOpen)) {
    render::TransferFunction& tf = ui_->edit;
    bool changed = false;
    ImGui::TextUnformatted("opacity per voxel over density");
    for (std::size_t i = 0; i < tf.opacityOverDensity.size(); ++i) {
      ImGui::PushID(int(i));
      float xy[2] = {float(tf.opacityOverDensity[i].x), float(tf.opacityOverDensity[i].y)};
      if (ImGui::SliderFloat2("density, opacity", xy, 0.0F, 1.0F)) {
        tf.opacityOverDensity[i] = {double(xy[0]), double(xy[1])};
        changed = true;
      }
      ImGui::PopID();
    }
    ImGui::TextUnformatted("colour over HU");
    for (std::size_t i = 0; i < tf.colorOverHu.size(); ++i) {
      ImGui::PushID(int(100 + i));
      float hu = float(tf.colorOverHu[i].hu);
      if (ImGui::DragFloat("HU", &hu, 2.0F, -1024.0F, 3071.0F)) {
        tf.colorOverHu[i].hu = double(hu);
        changed = true;
      }
      ImGui::SameLine();
      changed |= ImGui::ColorEdit3("##c", &tf.colorOverHu[i].color.x, ImGuiColorEditFlags_NoInputs);
      ImGui::PopID();
    }
    ImGui::TextUnformatted("baseline density over HU");
    for (std::size_t i = 0; i < tf.baselineOverHu.size(); ++i) {
      ImGui::PushID(int(200 + i));
      float xy[2] = {float(tf.baselineOverHu[i].x), float(tf.baselineOverHu[i].y)};
      if (ImGui::DragFloat2("HU, baseline", xy, 1.0F)) {
        tf.baselineOverHu[i] = {double(xy[0]), std::clamp(double(xy[1]), 0.0, 1.0)};
        changed = true;
      }
      ImGui::PopID();
    }
    if (changed) {
      try {
        applyTransfer(tf);
        ui_->transferError.clear();
      } catch (const InputError& e) {
        ui_->transferError = e.what();  // keep editing; the last valid function stays shown
      }
    }
    if (!ui_->transferError.empty()) {
      ImGui::TextColored(ImVec4(1, 0.4F, 0.3F, 1), "%s", ui_->transferError.c_str());
    }
    ImGui::Checkbox("shading", &settings_.shading);
    ImGui::SameLine();
    ImGui::Checkbox("gradient mix", &settings_.gradientMix);
    ImGui::SameLine();
    ImGui::Checkbox("charring", &settings_.charring);
  }
  if (ImGui::CollapsingHeader("Tissues (absorption, threshold)")) {
    // Live: an edit applies on the simulation thread before its next step (and is recorded
    // with --record); energy already absorbed stays, ablated voxels follow the threshold.
    ImGui::TextDisabled("mu: absorption per mm; threshold: J/mL (from the next step)");
    for (std::size_t c = 0; c < st.tissues.size(); ++c) {
      const Tissue& t = st.tissues[c];
      double mu = t.attenuationPerMm, thr = t.thresholdJPerMl;
      ImGui::PushID(int(300 + c));
      ImGui::Text("%s%s", t.name.c_str(), t.heatSink ? "  (heat sink)" : "");
      constexpr double kZero = 0.0, kMuMax = 10.0, kThrMax = 1e5;
      ImGui::PushItemWidth(120.0F);
      bool changed =
          ImGui::DragScalar("mu /mm", ImGuiDataType_Double, &mu, 0.001F, &kZero, &kMuMax, "%.4f");
      ImGui::SameLine();
      changed |=
          ImGui::DragScalar("J/mL", ImGuiDataType_Double, &thr, 1.0F, &kZero, &kThrMax, "%.0f");
      ImGui::PopItemWidth();
      ImGui::PopID();
      if (changed) {
        try {
          session_->setTissueResponse(int(c), mu, thr);
          ui_->tissueError.clear();
        } catch (const InputError& e) {
          ui_->tissueError = e.what();
        }
      }
    }
    if (!ui_->tissueError.empty()) {
      ImGui::TextColored(ImVec4(1, 0.4F, 0.3F, 1), "%s", ui_->tissueError.c_str());
    }
  }
  if (ImGui::CollapsingHeader("Beam")) {
    BeamSpec& b = ui_->beam;
    ImGui::Text("type %s", beamTypeName(b.shape));
    std::visit(
        [](auto& shape) {
          using T = std::decay_t<decltype(shape)>;
          float v = 0.0F;
          if constexpr (std::is_same_v<T, ParallelBeam>) {
            v = float(shape.radiusMm);
            if (ImGui::DragFloat("radius mm", &v, 0.5F, 0.5F, 200.0F)) {
              shape.radiusMm = double(v);
            }
          } else if constexpr (std::is_same_v<T, ConeBeam>) {
            v = float(shape.halfAngleDeg);
            if (ImGui::DragFloat("half angle deg", &v, 0.5F, 0.5F, 89.0F)) {
              shape.halfAngleDeg = double(v);
            }
          } else if constexpr (std::is_same_v<T, FocusedBeam>) {
            v = float(shape.focusDepthMm);
            if (ImGui::DragFloat("focus depth mm", &v, 0.5F, 1.0F, 300.0F)) {
              shape.focusDepthMm = double(v);
            }
          } else {
            v = float(shape.tipLengthMm);
            if (ImGui::DragFloat("active tip mm", &v, 0.5F, 1.0F, 60.0F)) {
              shape.tipLengthMm = double(v);
            }
          }
        },
        b.shape);
    float sp = float(b.raySpacingMm);
    if (ImGui::DragFloat("ray spacing mm", &sp, 0.05F, 0.1F, 5.0F)) {
      b.raySpacingMm = double(sp);
    }
    ImGui::DragInt("rays", &b.rays, 8.0F, 0, 100000);
    if (ImGui::Button("Apply beam")) {
      try {
        session_->setBeam(b);
        ui_->beamError.clear();
      } catch (const InputError& e) {
        ui_->beamError = e.what();
      }
    }
    if (!ui_->beamError.empty()) {
      ImGui::TextColored(ImVec4(1, 0.4F, 0.3F, 1), "%s", ui_->beamError.c_str());
    }
  }
  if (ImGui::CollapsingHeader("Keys")) {
    ImGui::TextWrapped(
        "[ / ]: opacity ramp down / up the density. Wheel: opacity x1.25 per notch. Left drag: orbit. "
        "P: pause. Esc: close. With --keyboard: A/D, W/S, Q/E move the tip 1 mm (Shift: 5 mm) along "
        "x, y, z; arrows tilt 5 deg; Space held: energy; +/-: power 5 W.");
  }
  ImGui::End();

  // Slice views below the volume view.
  std::array<render::Image, 3> imgs;
  const std::uint64_t ver = session_->slices(nullptr);
  if (ver != ui_->slicesSeen) {
    (void)session_->slices(&imgs);
    for (std::size_t a = 0; a < 3; ++a) {
      if (imgs[a].width == 0) {
        continue;
      }
      glBindTexture(GL_TEXTURE_2D, ui_->sliceTex[a]);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, imgs[a].width, imgs[a].height, 0, GL_RGBA, GL_FLOAT,
                   imgs[a].pixels.data());
      ui_->sliceSize[a] = {imgs[a].width, imgs[a].height};
    }
    ui_->slicesSeen = ver;
  }
  int fbW = 0, fbH = 0;
  glfwGetFramebufferSize(window_, &fbW, &fbH);
  const float sliceY = float(opt_.viewPx) + 4.0F;
  const float side = std::max(80.0F, std::min(float(opt_.viewPx) / 3.0F - 8.0F, float(fbH) - sliceY - 30.0F));
  const char* names[3] = {"axial", "coronal", "sagittal"};
  for (std::size_t a = 0; a < 3; ++a) {
    if (ui_->sliceSize[a].x == 0) {
      continue;
    }
    ImGui::SetNextWindowPos(ImVec2(4.0F + float(a) * (side + 8.0F), sliceY), ImGuiCond_Once);
    ImGui::Begin(names[a], nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    const float aspect = float(ui_->sliceSize[a].y) / float(ui_->sliceSize[a].x);
    // ImGui 1.86 takes a GL texture name as its void* ImTextureID.
    ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<std::uintptr_t>(ui_->sliceTex[a])),  // NOLINT(performance-no-int-to-ptr)
                 ImVec2(side, side * aspect));
    ImGui::End();
  }
  ImGui::Render();
  glViewport(0, 0, fbW, fbH);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

bool Viewer::frame() {
  glfwMakeContextCurrent(window_);
  glfwPollEvents();
  if (glfwWindowShouldClose(window_) == GLFW_TRUE) {
    return false;
  }
  gpu_->uploadBricks(session_->takeBricks());
  gpu_->render(camera_, settings_, overlays_);
  int fbW = 0, fbH = 0;
  glfwGetFramebufferSize(window_, &fbW, &fbH);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glViewport(0, 0, fbW, fbH);
  glClearColor(0.08F, 0.08F, 0.1F, 1.0F);
  glClear(GL_COLOR_BUFFER_BIT);
  // The volume view in the window's top-left corner (GL rows run bottom-up in both).
  glBindFramebuffer(GL_READ_FRAMEBUFFER, gpu_->framebuffer());
  glBlitFramebuffer(0, 0, opt_.viewPx, opt_.viewPx, 0, fbH - opt_.viewPx, opt_.viewPx, fbH, GL_COLOR_BUFFER_BIT,
                    GL_NEAREST);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  drawTool();
  if (opt_.ui) {
    drawUi();
  }
  glfwSwapBuffers(window_);
  const double t = nowS();
  if (lastFrameS_ >= 0.0) {
    const double ms = (t - lastFrameS_) * 1000.0;
    times_.meanMs = (times_.meanMs * double(times_.frames) + ms) / double(times_.frames + 1);
    times_.maxMs = std::max(times_.maxMs, ms);
    ++times_.frames;
  }
  lastFrameS_ = t;
  return true;
}

void Viewer::run(std::optional<std::uint64_t> maxFrames) {
  std::uint64_t n = 0;
  while ((!maxFrames || n < *maxFrames) && frame()) {
    ++n;
  }
}

}  // namespace ablate::viewer
