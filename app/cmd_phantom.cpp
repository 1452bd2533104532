// `ablate phantom NAME --out FILE.nrrd [--labels-out FILE]`: writes a procedural phantom.
#include <iostream>
#include <memory>
#include <string>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "ablate/phantoms.hpp"
#include "commands.hpp"

namespace ablate::app {
namespace {

struct PhantomArgs {
  std::string name;
  std::string out;
  std::string labelsOut;
  int sizeVoxels = 0;  // 0: the phantom's default
  double spacingMm = 0.0;
};

int runPhantom(const PhantomArgs& a) {
  phantoms::Phantom ph;
  const double sp = a.spacingMm;
  if (a.name == "layered-sphere") {
    ph = phantoms::layeredSphere(a.sizeVoxels > 0 ? a.sizeVoxels : 64, 4, sp > 0 ? sp : 1.0);
  } else if (a.name == "hard-cube") {
    ph = phantoms::hardCubeInSoftCube(a.sizeVoxels > 0 ? a.sizeVoxels : 64, sp > 0 ? sp : 1.0);
  } else if (a.name == "liver") {
    phantoms::LiverPhantomSpec s;
    if (a.sizeVoxels > 0) {
      s.sizeVoxels = a.sizeVoxels;
    }
    if (sp > 0) {
      s.spacingMm = sp;
    }
    ph = phantoms::liverPhantom(s);
  } else if (a.name == "slab") {
    ph = phantoms::slab(a.sizeVoxels > 0 ? a.sizeVoxels : 64, 50.0, 0, sp > 0 ? sp : 1.0);
  } else {
    throw InputError("phantom", "unknown phantom \"" + a.name +
                                    "\"; expected layered-sphere, hard-cube, liver or slab");
  }
  io::writeVolume(a.out, ph.hu);
  if (!a.labelsOut.empty()) {
    io::writeVolume(a.labelsOut, ph.labels);
  }
  const Grid& g = ph.hu.grid();
  std::cout << "phantom " << a.name << ": " << g.size.x << "x" << g.size.y << "x" << g.size.z
            << " voxels of " << g.spacingMm.x << " mm -> " << a.out << "\n";
  for (const auto& [value, label] : ph.labelNames) {
    std::cout << "  label " << value << ": " << label << "\n";
  }
  return 0;
}

}  // namespace

CommandRunner registerPhantom(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("phantom", "write a procedural phantom CT (and its labels) as NRRD/NIfTI");
  auto a = std::make_shared<PhantomArgs>();
  cmd->add_option("name", a->name, "layered-sphere | hard-cube | liver | slab")->required();
  cmd->add_option("--out", a->out, "CT output (.nrrd, .nii, .nii.gz)")->required();
  cmd->add_option("--labels-out", a->labelsOut, "label map output");
  cmd->add_option("--size", a->sizeVoxels, "voxels per axis")->check(integerIn(1, 512));
  cmd->add_option("--spacing", a->spacingMm, "voxel size in mm")->check(positiveFinite("mm"));
  return [cmd, a]() { return *cmd ? runPhantom(*a) : -1; };
}

}  // namespace ablate::app
