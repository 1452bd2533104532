// The viewer's ImGui panels (status, score, device, transfer functions, tissues, beam, keys)
// in the layout's docked column, the slice views in their regions, the region titles and the
// splitter bars (viewer_layout.hpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <variant>

#include "gl.hpp"
// GLFW after the GL header: it then includes no GL header of its own.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_internal.h>  // the context's window list (uiWindows_)
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include "viewer_ui.hpp"
#include "outputs_view.hpp"

namespace ablate::viewer {
namespace {

const char* statusName(devices::DeviceStatus s) {
  switch (s) {
    case devices::DeviceStatus::Ok: return "ok";
    case devices::DeviceStatus::Timeout: return "stale (timed out)";
    case devices::DeviceStatus::Disconnected: return "disconnected";
    case devices::DeviceStatus::Ended: return "ended";
  }
  return "?";
}

// A slice's text (legend, scale bar, orientation letters) at its image positions scaled to the
// displayed box, at the 14 px the CPU slice files use scaled alike, with a dark outline.
void drawSliceLabels(ImDrawList* dl, const std::vector<render::SliceLabel>& labels, const Rect& box,
                     float scale) {
  constexpr float kTextPx = 14.0F, kLeastPx = 9.0F;  // images::drawLabels' size; least legible
  const float px = std::clamp(kTextPx * scale, kLeastPx, 20.0F);
  // Shrunk below legible, the legend's lines would overlap: only the orientation letters stay.
  const bool lettersOnly = kTextPx * scale < kLeastPx;
  dl->PushClipRect(ImVec2(float(box.x), float(box.y)), ImVec2(float(box.x + box.w), float(box.y + box.h)), true);
  // A label's backdrop (images::drawLabels darkens the text's row in PNGs) is left out: the
  // outline below keeps the text legible, and the box keeps the slice image's own pixels.
  for (const render::SliceLabel& l : labels) {
    if (lettersOnly && l.text.size() > 1) {
      continue;
    }
    const ImVec2 at(float(box.x) + float(l.xPx) * scale, float(box.y) + float(l.yPx) * scale);
    for (const ImVec2 d : {ImVec2(-1, 0), ImVec2(1, 0), ImVec2(0, -1), ImVec2(0, 1)}) {
      dl->AddText(nullptr, px, ImVec2(at.x + d.x, at.y + d.y), IM_COL32(0, 0, 0, 255), l.text.c_str());
    }
    dl->AddText(nullptr, px, at, ImGui::ColorConvertFloat4ToU32(ImVec4(l.color.r, l.color.g, l.color.b, 1.0F)),
                l.text.c_str());
  }
  dl->PopClipRect();
}

}  // namespace

void Viewer::drawUi() {
  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  const LiveStatus st = session_->status();
  drawLayoutChrome();
  // The panels live in the layout's docked column: placed every frame, never moved, resized
  // or brought in front of the images; they scroll inside it.
  const Rect& col = layout_.panels;
  ImGui::SetNextWindowPos(ImVec2(float(col.x), float(col.y)), ImGuiCond_Always);
  ImGui::SetNextWindowSize(ImVec2(float(col.w), float(col.h)), ImGuiCond_Always);
  constexpr ImGuiWindowFlags kDocked = ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                                       ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoTitleBar |
                                       ImGuiWindowFlags_NoSavedSettings |
                                       ImGuiWindowFlags_NoBringToFrontOnFocus;
  ImGui::Begin("Ablate", nullptr, kDocked);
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

  drawScorePanel(st);
  drawDevicePanel(st);
  drawNeedlePanel(st);
  drawTransferPanel();
  drawTissuePanel(st);
  drawBeamPanel();
  drawKeysPanel();
  ImGui::End();

  drawSliceViews();
  ImGui::Render();
  // What was on screen this frame, for tests: every ImGui window drawn (popups included).
  uiWindows_.clear();
  for (const ImGuiWindow* w : ImGui::GetCurrentContext()->Windows) {
    if (w->Active && !w->Hidden && !w->IsFallbackWindow) {
      const int x0 = int(std::floor(w->Pos.x)), y0 = int(std::floor(w->Pos.y));
      const int x1 = int(std::ceil(w->Pos.x + w->Size.x)), y1 = int(std::ceil(w->Pos.y + w->Size.y));
      uiWindows_.push_back({w->Name, Rect{x0, y0, x1 - x0, y1 - y0}});
    }
  }
  int fbW = 0, fbH = 0;
  glfwGetFramebufferSize(window_, &fbW, &fbH);
  glViewport(0, 0, fbW, fbH);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}


void Viewer::drawScorePanel(const LiveStatus& st) {
  if (ImGui::CollapsingHeader("Score", ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::Text("coverage        %.1f %%", st.coverage * 100.0);
    ImGui::Text("tumour ablated  %.3f mL", st.tumourAblatedMl);
    ImGui::Text("healthy ablated %.3f mL", st.healthyAblatedMl);
    if (st.maxTemperatureC && st.emittedJ <= 0.0) {
      // An RF needle under bioheat: the generator's energy, not rays.
      ImGui::Text("heat            %.1f J (%.1f J requested)", st.thermalDeliveredJ,
                  st.thermalRequestedJ);
    } else {
      ImGui::Text("energy          %.1f J delivered, %.1f J absorbed", st.emittedJ, st.absorbedJ);
    }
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
    drawMarginMap(st);
  }
}

// The last score's margin map (margin_map.png's image: the tumour's surface coloured by its
// local margin), fitted to the panel's width; asked for with Score now.
void Viewer::drawMarginMap(const LiveStatus& st) {
  if (st.marginMapVersion != ui_->marginSeen) {
    ui_->marginSeen = st.marginMapVersion;
    ui_->marginSize = {};
    if (st.marginMap) {
      const render::Image& img = *st.marginMap;
      glBindTexture(GL_TEXTURE_2D, ui_->marginTex);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, img.width, img.height, 0, GL_RGBA, GL_FLOAT,
                   img.pixels.data());
      ui_->marginSize = {img.width, img.height};
    }
  }
  if (ui_->marginSize.x == 0) {
    if (st.score) {
      ImGui::TextDisabled("margin map: no scored tumour");
    }
    return;
  }
  const double marginMm = st.score && (*st.score)["marginMm"].is_number()
                              ? (*st.score)["marginMm"].get<double>()
                              : 0.0;
  ImGui::Text("margin map at t = %.1f s", st.scoreAtS);
  ImGui::TextWrapped("red: m < 0 (residual), amber: 0 <= m < %g mm, green: m >= %g mm", marginMm,
                     marginMm);
  const float w = ImGui::GetContentRegionAvail().x;
  const float h = w * float(ui_->marginSize.y) / float(ui_->marginSize.x);
  // ImGui 1.86 takes a GL texture name as its void* ImTextureID.
  ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<std::uintptr_t>(ui_->marginTex)),  // NOLINT(performance-no-int-to-ptr)
               ImVec2(w, h));
}

void Viewer::drawDevicePanel(const LiveStatus& st) {
  if (ImGui::CollapsingHeader("Device", ImGuiTreeNodeFlags_DefaultOpen)) {
    const bool connected = st.deviceStatus != devices::DeviceStatus::Disconnected;
    ImGui::Text("%s", st.deviceName.c_str());
    ImGui::Text("connected %s   armed %s   energy %s   stale %s", connected ? "yes" : "no",
                connected && st.deviceStatus == devices::DeviceStatus::Ok ? "yes" : "no",
                st.energyOn ? "ON" : "off", st.deviceStatus == devices::DeviceStatus::Timeout ? "yes" : "no");
    ImGui::Text("status %s, %.0f W, tip (%.1f, %.1f, %.1f) mm", statusName(st.deviceStatus), st.tool.powerW,
                st.tool.tipMm.x, st.tool.tipMm.y, st.tool.tipMm.z);
    ImGui::Text("power  %.1f W requested, %.1f W delivered", st.requestedPowerW, st.deliveredPowerW);
    if (st.maxTemperatureC) {
      ImGui::Text("tissue max %.1f degC, generator roll-offs %llu", *st.maxTemperatureC,
                  static_cast<unsigned long long>(st.rollOffs));
    }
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
}

void Viewer::drawTransferPanel() {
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
}

void Viewer::drawTissuePanel(const LiveStatus& st) {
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
}

void Viewer::drawBeamPanel() {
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
}

void Viewer::drawNeedlePanel(const LiveStatus& st) {
  if (!st.needle || !ImGui::CollapsingHeader("Needle", ImGuiTreeNodeFlags_DefaultOpen)) {
    return;
  }
  const NeedleReport& n = *st.needle;
  if (st.criticalAhead) {
    ImGui::TextColored(ImVec4(1.0F, 0.3F, 0.2F, 1.0F), "WARNING: %s %.1f mm ahead on the track",
                       st.criticalAhead->structure.c_str(), st.criticalAhead->distanceMm);
  }
  ImGui::Text("insertions %d (repositionings %d)   track %.1f mm", n.insertions,
              n.repositionings, n.trackLengthMm);
  ImGui::Text("critical punctures %d", n.criticalPunctures);
  for (const auto& [name, lengthMm] : n.structuresCrossed) {
    ImGui::Text("  %-16s %.1f mm", name.c_str(), lengthMm);
  }
  ImGui::Text("control scans %d   DLP %.1f mGy cm%s", n.controlScans, n.doseLengthProductMGyCm,
              st.ctGuided ? "   (CT-guided: C scans)" : "");
}

void Viewer::drawKeysPanel() {
  if (ImGui::CollapsingHeader("Keys")) {
    ImGui::TextWrapped(
        "[ / ]: opacity ramp down / up the density. Wheel: opacity x1.25 per notch; Ctrl+wheel: zoom. "
        "F: close in on the cut-away; R: the scenario's view. Left drag in the 3D view: "
        "orbit; on a bar between regions: resize them. "
        "P: pause. C: control scan (needle). Esc: close. With --keyboard: A/D, W/S, Q/E move the tip 1 mm (Shift: 5 mm) along "
        "x, y, z; arrows tilt 5 deg; Space held: energy; +/-: power 5 W.");
  }
}

void Viewer::drawLayoutChrome() {
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  const ImGuiIO& io = ImGui::GetIO();
  const int hover = activeSplitter_ >= 0 ? activeSplitter_
                    : io.WantCaptureMouse ? -1
                                          : splitterAt(layout_, {io.MousePos.x, io.MousePos.y});
  for (int i = 0; i < kSplitters; ++i) {
    const Rect& r = layout_.splitters[std::size_t(i)];
    dl->AddRectFilled(ImVec2(float(r.x), float(r.y)), ImVec2(float(r.x + r.w), float(r.y + r.h)),
                      i == hover ? IM_COL32(110, 140, 200, 255) : IM_COL32(45, 48, 56, 255));
  }
  if (hover >= 0) {
    const bool across = hover == int(Splitter::Panels) || hover == int(Splitter::Columns);
    ImGui::SetMouseCursor(across ? ImGuiMouseCursor_ResizeEW : ImGuiMouseCursor_ResizeNS);
  }
  const bool ct = scenario_.render.guidance == app::Guidance::Ct;
  const auto title = [&](const Region& r, const char* text) {
    dl->AddRectFilled(ImVec2(float(r.title.x), float(r.title.y)),
                      ImVec2(float(r.title.x + r.title.w), float(r.title.y + r.title.h)),
                      IM_COL32(28, 30, 36, 255));
    dl->PushClipRect(ImVec2(float(r.title.x), float(r.title.y)),
                     ImVec2(float(r.title.x + r.title.w), float(r.title.y + r.title.h)), true);
    dl->AddText(ImVec2(float(r.title.x) + 6.0F, float(r.title.y) + 3.0F), IM_COL32(220, 220, 225, 255), text);
    dl->PopClipRect();
  };
  title(layout_.view3d, ct ? "3D view: off under CT guidance (C: control scan)"
                           : "3D view   drag: orbit   Ctrl+wheel: zoom   F: focus   R: reset");
  const char* names[3] = {"axial", "coronal", "sagittal"};
  for (std::size_t a = 0; a < 3; ++a) {
    const std::string t = std::string(names[a]) +
                          (ct ? "   last control scan" : "   through " + app::toolSlicePlane(*setup_));
    title(layout_.slices[a], t.c_str());
  }
}

void Viewer::drawSliceViews() {
  // Each slice in its region's image box, at its extent's aspect (square pixels in mm).
  const std::uint64_t ver = session_->slices(static_cast<SliceSet*>(nullptr));
  if (ver != ui_->slicesSeen) {
    SliceSet set;
    (void)session_->slices(&set);
    const std::array<render::Image, 3>& imgs = set.images;
    ui_->sliceLabels = std::move(set.labels);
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
  // Rendered at the size shown (its long side, in steps of 32 px so a drag re-renders rarely):
  // pixel for pixel, and no dearer than the screen needs.
  int shownPx = 0;
  for (const Region& r : layout_.slices) {
    shownPx = std::max({shownPx, r.image.w, r.image.h});
  }
  session_->setSliceSizePx(std::clamp((shownPx + 31) / 32 * 32, 128, 4096));
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  for (std::size_t a = 0; a < 3; ++a) {
    if (ui_->sliceSize[a].x == 0) {
      continue;
    }
    const Rect& r = layout_.slices[a].image;
    // ImGui 1.86 takes a GL texture name as its void* ImTextureID.
    dl->AddImage(reinterpret_cast<ImTextureID>(static_cast<std::uintptr_t>(ui_->sliceTex[a])),  // NOLINT(performance-no-int-to-ptr)
                 ImVec2(float(r.x), float(r.y)), ImVec2(float(r.x + r.w), float(r.y + r.h)));
    drawSliceLabels(dl, ui_->sliceLabels[a], r, float(r.w) / float(ui_->sliceSize[a].x));
  }
}
}  // namespace ablate::viewer
