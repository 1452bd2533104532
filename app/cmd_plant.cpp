// `ablate plant CT --center x,y,z --radii a,b,c ... --out CT_OUT --labels-out LABELS_OUT`:
// turns a normal CT into a practice case by planting a synthetic lesion.
#include <iomanip>
#include <iostream>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "ablate/lesion.hpp"
#include "commands.hpp"

namespace ablate::app {
namespace {

struct PlantArgs {
  std::string ct;
  std::string labels;
  std::string seriesUid;
  std::vector<double> center;
  std::vector<double> radii;
  LesionSpec spec;
  int label = 0;  // 0: the lowest value not yet used in the label map
  std::string out;
  std::string labelsOut;
};

int runPlant(PlantArgs& a) {
  io::CtReadOptions opt;
  opt.seriesUid = a.seriesUid;
  HuVolume ct = io::readCt(a.ct, opt);
  io::LabelMap labels;
  labels.labels = LabelVolume(ct.grid(), 0);
  if (!a.labels.empty()) {
    labels = io::readLabels(a.labels, ct.grid());
  }
  LesionSpec s = a.spec;
  s.centerMm = {a.center[0], a.center[1], a.center[2]};
  s.radiiMm = {a.radii[0], a.radii[1], a.radii[2]};
  s.label = a.label;
  if (s.label == 0) {
    std::vector<bool> used(256, false);
    for (std::uint8_t v : labels.labels.values()) {
      used[v] = true;
    }
    s.label = 1;
    while (s.label < 256 && used[std::size_t(s.label)]) {
      ++s.label;
    }
    if (s.label == 256) {
      throw InputError("--label", "all label values 1..255 are in use; pick one");
    }
  }
  const std::size_t n = plantLesion(ct, labels.labels, s);
  io::writeVolume(a.out, ct);
  io::writeVolume(a.labelsOut, labels.labels);
  const double wantMl =
      4.0 / 3.0 * std::numbers::pi * s.radiiMm.x * s.radiiMm.y * s.radiiMm.z * 1e-3;
  std::cout << std::fixed << std::setprecision(2) << "planted " << s.name << ": label " << s.label
            << ", " << n << " voxels, " << double(n) * ct.grid().voxelVolumeMl()
            << " mL (requested " << wantMl << " mL)\n  CT -> " << a.out << "\n  labels -> "
            << a.labelsOut << "\n";
  return 0;
}

}  // namespace

CommandRunner registerPlant(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "plant", "plant a synthetic lesion in a CT (a practice case from a normal scan)");
  auto a = std::make_shared<PlantArgs>();
  cmd->add_option("ct", a->ct, "CT: DICOM folder, .nii(.gz), .nrrd, .nhdr, .mha, .mhd, .inv3")
      ->required();
  cmd->add_option("--labels", a->labels, "existing label map to add the lesion to");
  cmd->add_option("--series", a->seriesUid,
                  "DICOM SeriesInstanceUID when the folder holds several");
  cmd->add_option("--center", a->center, "lesion centre x,y,z in world LPS mm")
      ->required()
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--radii", a->radii, "semi-axes a,b,c in mm")
      ->required()
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--lobulation", a->spec.lobulation, "0 (ellipsoid) .. 0.5");
  cmd->add_option("--seed", a->spec.seed, "seed of the lobulation");
  cmd->add_option("--contrast", a->spec.contrastHu,
                  "HU relative to the surroundings (default -40)");
  cmd->add_option("--edge", a->spec.edgeMm, "smooth boundary width in mm (default 1.5)");
  cmd->add_option("--label", a->label, "label value 1..255 (default: lowest unused)");
  cmd->add_option("--name", a->spec.name, "lesion name (default tumour)");
  cmd->add_option("--out", a->out, "CT output (.nrrd, .nii, .nii.gz)")->required();
  cmd->add_option("--labels-out", a->labelsOut, "label map output (.nrrd, .nii, .nii.gz)")
      ->required();
  return [cmd, a]() { return *cmd ? runPlant(*a) : -1; };
}

}  // namespace ablate::app
