// `ablate convert IN OUT`: any CT Ablate reads (DICOM, InVesalius .inv3, ...) to NRRD/NIfTI,
// geometry kept and no patient attributes carried over.
#include <iostream>
#include <memory>
#include <string>

#include "ablate/io.hpp"
#include "commands.hpp"

namespace ablate::app {

CommandRunner registerConvert(CLI::App& app) {
  auto* cmd = app.add_subcommand("convert",
                                 "convert a CT (DICOM folder, .inv3, ...) to .nrrd/.nii/.nii.gz");
  auto in = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto series = std::make_shared<std::string>();
  cmd->add_option("in", *in, "CT input")->required();
  cmd->add_option("out", *out, "output (.nrrd, .nii, .nii.gz)")->required();
  cmd->add_option("--series", *series, "DICOM SeriesInstanceUID when the folder holds several");
  return [cmd, in, out, series]() {
    if (!*cmd) {
      return -1;
    }
    io::CtReadOptions opt;
    opt.seriesUid = *series;
    const HuVolume ct = io::readCt(*in, opt);
    io::writeVolume(*out, ct);
    const Grid& g = ct.grid();
    std::cout << "converted " << g.size.x << "x" << g.size.y << "x" << g.size.z << " voxels ("
              << g.spacingMm.x << " x " << g.spacingMm.y << " x " << g.spacingMm.z << " mm) -> "
              << *out << "\n";
    return 0;
  };
}

}  // namespace ablate::app
