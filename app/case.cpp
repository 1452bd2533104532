#include "case.hpp"

#include "ablate/io.hpp"
#include "ablate/lesion.hpp"
#include "ablate/phantoms.hpp"

namespace ablate::app {

namespace {

phantoms::Phantom makePhantom(const VolumeSource& v) {
  const int size = v.sizeVoxels > 0 ? v.sizeVoxels : 64;
  const double spacingMm = v.spacingMm > 0 ? v.spacingMm : 1.0;
  switch (v.phantom.value_or(PhantomKind::Slab)) {
    case PhantomKind::LayeredSphere:
      return phantoms::layeredSphere(size, 4, spacingMm);
    case PhantomKind::HardCube:
      return phantoms::hardCubeInSoftCube(size, spacingMm);
    case PhantomKind::Liver: {
      phantoms::LiverPhantomSpec spec;
      if (v.sizeVoxels > 0) {
        spec.sizeVoxels = v.sizeVoxels;
      }
      if (v.spacingMm > 0) {
        spec.spacingMm = v.spacingMm;
      }
      if (v.tumourRadiusMm > 0) {
        spec.tumourRadiusMm = v.tumourRadiusMm;
      }
      if (v.vesselRadiusMm > 0) {
        spec.vesselRadiusMm = v.vesselRadiusMm;
      }
      spec.vesselGapMm = v.vesselGapMm.value_or(spec.vesselGapMm);
      return phantoms::liverPhantom(spec);
    }
    case PhantomKind::Slab:
      break;
  }
  return phantoms::slab(size, 50.0, 0, spacingMm);
}

int labelValue(const std::map<int, std::string>& names, const std::string& name) {
  for (const auto& [v, n] : names) {
    if (n == name) {
      return v;
    }
  }
  return 0;
}

std::string labelList(const std::map<int, std::string>& names) {
  std::string s;
  for (const auto& [v, n] : names) {
    s += (s.empty() ? "" : ", ") + n + " (" + std::to_string(v) + ")";
  }
  return s.empty() ? "none" : s;
}

}  // namespace

TissueRules buildTissueRules(const Scenario& s, const std::map<int, std::string>& labelNames,
                             std::vector<ThermalTissue>* thermal) {
  std::vector<TissueRule> rules;
  std::vector<bool> fromPreset;
  if (!s.preset.empty()) {
    for (auto& r : readPreset(presetPath(s.preset))) {
      rules.push_back(r);
      fromPreset.push_back(true);
    }
  }
  for (const TissueRule& r : s.rules) {
    bool replaced = false;
    for (std::size_t i = 0; i < rules.size(); ++i) {
      if (rules[i].name == r.name && rules[i].label == r.label &&
          rules[i].huRange.has_value() == r.huRange.has_value()) {
        rules[i] = r;
        fromPreset[i] = false;
        replaced = true;
      }
    }
    if (!replaced) {
      rules.push_back(r);
      fromPreset.push_back(false);
    }
  }
  TissueRules out;
  std::map<std::string, int> classOf;
  std::vector<const TissueRule*> ruleOf;  // per class: the definition that won
  auto classFor = [&](const TissueRule& r) {
    if (auto it = classOf.find(r.name); it != classOf.end()) {
      out.table.tissues[std::size_t(it->second)] = r.tissue;  // the later definition wins
      ruleOf[std::size_t(it->second)] = &r;
      return it->second;
    }
    const int c = int(out.table.tissues.size());
    if (c > 255) {
      throw InputError(where(s, r.jsonPath), "more than 256 tissues");
    }
    out.table.tissues.push_back(r.tissue);
    ruleOf.push_back(&r);
    classOf[r.name] = c;
    return c;
  };
  for (std::size_t i = 0; i < rules.size(); ++i) {
    const TissueRule& r = rules[i];
    const int c = classFor(r);
    if (r.huRange) {
      out.huRules.push_back({(*r.huRange)[0], (*r.huRange)[1], c});
    }
    if (r.label) {
      const int v = labelValue(labelNames, *r.label);
      if (v == 0) {
        if (fromPreset[i]) {
          continue;  // a preset's rule for a structure this case lacks
        }
        throw InputError(
            where(s, r.jsonPath + ".label"),
            "no label named \"" + *r.label + "\" (labels: " + labelList(labelNames) + ")");
      }
      out.labelRules[v] = c;
    }
  }
  // The table's own checks name class indices, not JSON paths: report them under "tissues"
  // (each rule's values were checked at its own path while parsing).
  try {
    out.validate("tissues");
  } catch (const InputError& e) {
    throw InputError(where(s, "tissues"), e.problem());
  }
  if (thermal != nullptr) {
    thermal->clear();
    for (const TissueRule* r : ruleOf) {
      if (!r->thermal) {
        throw InputError(where(s, r->jsonPath + ".thermal"),
                         "physics.model \"bioheat\" needs thermal properties: no thermal preset "
                         "is named \"" + r->name +
                             "\"; add \"thermal\" (liver, tumour, blood, fat, muscle, bone, air)");
      }
      thermal->push_back(*r->thermal);
    }
  }
  return out;
}

Case loadCase(const Scenario& s) {
  Case c;
  if (s.volume.path) {
    c.ct = atField(s, "volume.path", [&] {
      io::CtReadOptions opt;
      opt.seriesUid = s.volume.seriesUid;
      return io::readCt(*s.volume.path, opt);
    });
    c.labels = LabelVolume(c.ct.grid(), std::uint8_t{0});
  } else {
    phantoms::Phantom p = atField(s, "volume", [&] { return makePhantom(s.volume); });
    c.ct = std::move(p.hu);
    c.labels = std::move(p.labels);
    c.labelNames = std::move(p.labelNames);
  }
  if (s.labels) {
    // A DICOM SEG must share a DICOM CT's Frame of Reference (other label files ignore it).
    io::LabelReadOptions lo;
    if (s.volume.path) {
      lo.frameOfReferenceUid = atField(s, "volume.path", [&] {
        io::CtReadOptions opt;
        opt.seriesUid = s.volume.seriesUid;
        return io::ctFrameOfReference(*s.volume.path, opt);
      });
    }
    io::LabelMap m = atField(s, "labels.path",
                             [&] { return io::readLabels(s.labels->path, c.ct.grid(), lo); });
    c.labels = std::move(m.labels);
    for (const auto& [v, n] : m.names) {
      c.labelNames[v] = n;
    }
    for (const auto& [v, n] : s.labels->names) {
      c.labelNames[v] = n;
    }
  }
  for (std::size_t i = 0; i < s.lesions.size(); ++i) {
    const LesionEntry& e = s.lesions[i];
    const std::string path = "lesions[" + std::to_string(i) + "]";
    LesionSpec spec;
    spec.centerMm = s.toWorld(e.centerMm);
    spec.radiiMm = {e.radiiMm[0], e.radiiMm[1], e.radiiMm[2]};
    spec.lobulation = e.lobulation;
    spec.seed = e.seed;
    spec.contrastHu = e.contrastHu;
    spec.edgeMm = e.edgeMm;
    spec.name = e.name;
    spec.label = e.label;
    if (spec.label == 0) {
      spec.label = labelValue(c.labelNames, e.name);
      for (int v = 1; spec.label == 0 && v < 256; ++v) {
        if (!c.labelNames.count(v)) {
          spec.label = v;
        }
      }
    }
    const std::size_t voxels = atField(s, path, [&] { return plantLesion(c.ct, c.labels, spec); });
    if (voxels == 0) {
      throw InputError(where(s, path + ".centerMm"), "the lesion lies outside the volume");
    }
    c.labelNames[spec.label] = e.name;
  }
  c.rules = buildTissueRules(s, c.labelNames,
                             s.physics.model == PhysicsModel::Bioheat ? &c.thermal : nullptr);
  c.classes = classify(c.ct, &c.labels, c.rules);
  if (!s.score.tumour.empty()) {
    c.tumourLabel = labelValue(c.labelNames, s.score.tumour);
    if (c.tumourLabel == 0) {
      throw InputError(
          where(s, "score.tumour"),
          "no label named \"" + s.score.tumour + "\" (labels: " + labelList(c.labelNames) + ")");
    }
    if (auto it = c.rules.labelRules.find(c.tumourLabel); it != c.rules.labelRules.end()) {
      c.tumourClass = it->second;
    }
  }
  for (std::size_t i = 0; i < s.score.critical.size(); ++i) {
    const int v = labelValue(c.labelNames, s.score.critical[i]);
    if (v == 0) {
      throw InputError(where(s, "score.critical[" + std::to_string(i) + "]"),
                       "no label named \"" + s.score.critical[i] +
                           "\" (labels: " + labelList(c.labelNames) + ")");
    }
    c.criticalLabels[s.score.critical[i]] = v;
  }
  return c;
}

}  // namespace ablate::app
