#pragma once
// `ablate view`: a GLFW window (OpenGL 4.3 core) showing a practice case live. The simulation
// runs on its own thread (LiveSession) at the scenario's fixed time step; every frame takes the
// bricks it changed, uploads them (GpuRaycaster), ray casts the volume on the GPU, draws the
// tool, the three slice views and Dear ImGui panels (transfer functions, tissues, beam, score,
// device, recording). Input: the scenario's device (scripted, recording or live HID) or, with
// `keyboardTool`, mouse and keyboard (bindings in app/viewer/README.md).
//
// Ownership: the Viewer owns the window, the case, the session and every GL object; it is
// used from one thread (the one that created it).
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ablate/render.hpp"
#include "live_session.hpp"
#include "scenario.hpp"
#include "session.hpp"
#include "viewer_layout.hpp"

struct GLFWwindow;

namespace ablate::viewer {

class GpuRaycaster;

// No display, or no OpenGL 4.3 core context: the one message `ablate view` prints.
class DisplayError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ViewerOptions {
  int viewPx = 512;                       // the volume view renders viewPx × viewPx
  bool visible = true;                    // false: hidden window (tests, benchmarks)
  bool ui = true;                         // ImGui panels and slice views
  int threads = 1;                        // deposition threads
  double speed = 1.0;                     // simulated s per wall s; <= 0: as fast as possible
  std::optional<double> durationS;        // overrides simulation.durationS
  bool keyboardTool = false;              // mouse/keyboard drive the tool instead of the device
  std::optional<std::filesystem::path> recordTo;  // record the device stream (JSON Lines)
  std::optional<std::filesystem::path> replay;    // replay a recording instead of the device
  std::unique_ptr<devices::ToolDevice> device;    // overrides everything above (tests)
};

// An ImGui window drawn in the last frame, where it was (window pixels).
struct UiWindow {
  std::string name;
  Rect rect;
};

// Frame timing since the viewer opened.
struct FrameTimes {
  std::uint64_t frames = 0;
  double meanMs = 0.0;
  double maxMs = 0.0;
  // The same until the simulation finished: frames drawn while it was stepping.
  std::uint64_t framesWhileStepping = 0;
  double meanMsWhileStepping = 0.0;
};

class Viewer {
 public:
  // Loads the case and opens the window; throws DisplayError without a usable display and
  // InputError for a bad scenario.
  Viewer(const app::Scenario& scenario, ViewerOptions options);
  ~Viewer();  // stops the simulation (the recording stays valid) and closes the window
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  // Polls events, uploads changed bricks, draws and swaps. False once the window should close.
  bool frame();
  // Frames until the window closes (or `maxFrames` frames when given).
  void run(std::optional<std::uint64_t> maxFrames = std::nullopt);

  [[nodiscard]] GLFWwindow* window() const { return window_; }
  [[nodiscard]] LiveSession& session() { return *session_; }
  [[nodiscard]] const app::Case& scenarioCase() const { return setup_->scenarioCase(); }
  [[nodiscard]] const render::Camera& camera() const { return camera_; }
  [[nodiscard]] const render::RenderSettings& renderSettings() const { return settings_; }
  [[nodiscard]] const render::Overlays& overlays() const { return overlays_; }
  [[nodiscard]] const render::TransferFunction& transferFunction() const;
  // The last frame's volume view, read back from its framebuffer (row 0 at the top).
  [[nodiscard]] render::Image readVolumeView() const;
  // Draws one frame and returns the whole window as drawn (row 0 at the top), before the swap.
  [[nodiscard]] render::Image captureWindow();
  // The layout of the last frame (with panels: 3D view, slices, panel column, splitters).
  [[nodiscard]] const Layout& layout() const { return layout_; }
  [[nodiscard]] const LayoutSplits& splits() const { return splits_; }
  void setSplits(const LayoutSplits& s) { splits_ = s; }
  // The ImGui windows of the last frame (the docked panel column, any popup or tooltip).
  [[nodiscard]] const std::vector<UiWindow>& uiWindows() const { return uiWindows_; }
  [[nodiscard]] FrameTimes frameTimes() const { return times_; }
  [[nodiscard]] std::uint64_t bricksUploaded() const;

  // Input handlers the GLFW callbacks call (also reachable through glfwGet*Callback).
  void onKey(int key, int action, int mods);
  void onScroll(double dx, double dy);
  void onMouseButton(int button, int action, int mods);
  void onCursor(double x, double y);
  // The 3D camera: in onto the session's cut-away box (F; focusCamera), or its distance (the
  // orthographic view's height) scaled by `factor` (Ctrl + wheel: 1.2 a notch).
  void focusView();
  void zoom(double factor);

  struct KeyboardTool;  // the pose mouse and keyboard set (viewer.cpp)

 private:
  struct Ui;
  void drawUi();  // the panels and slice views (viewer_ui.cpp)
  void drawScorePanel(const LiveStatus& st);
  void drawMarginMap(const LiveStatus& st);
  void drawDevicePanel(const LiveStatus& st);
  void drawNeedlePanel(const LiveStatus& st);
  void drawTransferPanel();
  void drawTissuePanel(const LiveStatus& st);
  void drawBeamPanel();
  void drawKeysPanel();
  void drawSliceViews();
  void drawLayoutChrome();  // region titles, splitter bars and their mouse cursor
  void updateLayout();      // layout_ for the window's current size
  void drawVolumeView();    // the ray caster's image into its square, and the tool over it
  [[nodiscard]] Rect volumeRect() const;  // where the 3D image goes (window pixels)
  void updateCutaway();  // the session's latest cut-away, a plane turned to this camera
  void drawTool();
  void applyTransfer(const render::TransferFunction& tf);

  const app::Scenario& scenario_;
  ViewerOptions opt_;
  std::unique_ptr<app::Session> setup_;  // the case, device and stepper (session_ steps it)
  GLFWwindow* window_ = nullptr;
  std::unique_ptr<GpuRaycaster> gpu_;
  std::unique_ptr<LiveSession> session_;
  std::shared_ptr<KeyboardTool> keyboard_;
  std::unique_ptr<Ui> ui_;
  render::Camera camera_;
  render::Camera homeCamera_;  // the scenario's camera (R returns to it)
  render::RenderSettings settings_;
  render::Overlays overlays_;
  FrameTimes times_;
  double lastFrameS_ = -1.0;
  bool dragging_ = false;
  double dragX_ = 0.0, dragY_ = 0.0;
  glm::dvec2 cursor_{-1.0};  // the pointer, window pixels
  LayoutSplits splits_;
  Layout layout_;
  int activeSplitter_ = -1;                 // the splitter being dragged, -1: none
  std::array<glm::dvec2, 3> sliceMm_{};     // each slice's extent in mm (its aspect)
  std::vector<UiWindow> uiWindows_;
  render::Image* capture_ = nullptr;        // set while captureWindow draws
};

}  // namespace ablate::viewer
