#pragma once
// Writes small synthetic CT DICOM series into a folder for tests (ITK/GDCM), one file per slice.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <itkGDCMImageIO.h>
#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkMetaDataObject.h>

namespace ablate::testing {

struct SeriesSpec {
  std::string seriesUid = "1.2.826.0.1.3680043.9.7777.1";
  std::string modality = "CT";
  std::vector<double> zMm = {0.0, 2.5, 5.0, 7.5};  // slice positions along the normal
  int nx = 16, ny = 12;
  double pixelMm = 0.7;
  double originXMm = -20.0, originYMm = 10.0;
  bool compress = false;  // JPEG 2000 (lossless)
  std::string patientName = "ANON^TEST";
  std::string patientId = "ID0";
  std::string birthDate = "19000101";
  std::string accession = "ACC0";
  std::string filePrefix = "slice";
  std::string frameOfReferenceUid = "1.2.826.0.1.3680043.9.7777.2";
};

// HU of voxel (i, j) in slice s: a pattern that makes misordered slices visible.
inline std::int16_t fixtureHu(int i, int j, int s) {
  return std::int16_t(-1000 + 37 * i + 11 * j + 300 * s);
}

inline void writeSeries(const std::filesystem::path& dir, const SeriesSpec& spec) {
  std::filesystem::create_directories(dir);
  using Image = itk::Image<std::int16_t, 3>;
  for (std::size_t s = 0; s < spec.zMm.size(); ++s) {
    auto img = Image::New();
    Image::SizeType size;
    size[0] = itk::SizeValueType(spec.nx);
    size[1] = itk::SizeValueType(spec.ny);
    size[2] = 1;
    img->SetRegions(Image::RegionType(size));
    Image::SpacingType sp;
    sp[0] = spec.pixelMm;
    sp[1] = spec.pixelMm;
    sp[2] = 1.0;
    img->SetSpacing(sp);
    Image::PointType org;
    org[0] = spec.originXMm;
    org[1] = spec.originYMm;
    org[2] = spec.zMm[s];
    img->SetOrigin(org);
    img->Allocate();
    for (int j = 0; j < spec.ny; ++j)
      for (int i = 0; i < spec.nx; ++i) {
        Image::IndexType idx;
        idx[0] = i;
        idx[1] = j;
        idx[2] = 0;
        img->SetPixel(idx, fixtureHu(i, j, int(s)));
      }
    auto io = itk::GDCMImageIO::New();
    io->KeepOriginalUIDOn();
    if (spec.compress) {
      io->SetUseCompression(true);
      io->SetCompressionType(itk::GDCMImageIO::JPEG2000);
    }
    // The writer hands the image's dictionary to the ImageIO, so the tags go on the image.
    itk::MetaDataDictionary& d = img->GetMetaDataDictionary();
    auto set = [&](const char* tag, const std::string& v) {
      itk::EncapsulateMetaData<std::string>(d, tag, v);
    };
    set("0008|0060", spec.modality);
    set("0008|0016", "1.2.840.10008.5.1.4.1.1.2");  // CT Image Storage
    set("0020|000d", "1.2.826.0.1.3680043.9.7777.0");
    set("0020|000e", spec.seriesUid);
    set("0008|0018", spec.seriesUid + "." + std::to_string(s + 1));
    set("0020|0013", std::to_string(s + 1));
    set("0020|0052", spec.frameOfReferenceUid);
    set("0010|0010", spec.patientName);
    set("0010|0020", spec.patientId);
    set("0010|0030", spec.birthDate);
    set("0008|0050", spec.accession);
    set("0028|1052", "0");
    set("0028|1053", "1");
    auto w = itk::ImageFileWriter<Image>::New();
    w->SetImageIO(io);
    w->SetInput(img);
    w->SetUseCompression(spec.compress);  // the writer overrides the ImageIO's setting
    // Files named in reverse order so the reader must sort by position, not by name.
    w->SetFileName((dir / (spec.filePrefix + std::to_string(100 - s) + ".dcm")).string());
    w->Update();
  }
}

}  // namespace ablate::testing
