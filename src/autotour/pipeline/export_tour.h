#pragma once

// `autotour export DIR --format F -o OUT` (issue 17): a recorded tour's camera path for other
// tools. The poses are trajectory.tum's, the camera (up, intrinsics) and the scan those of
// summary.json's options; the formats that name images (COLMAP, nerfstudio) get the views
// rendered again at the export's size along the path (the same field of view, through the LOD
// with its budget scaled to the pixels), so that a posed-image dataset for 3D Gaussian
// splatting or NeRF training comes out of one command. Writers and conventions: tour/export.h.

#include <cstddef>
#include <functional>
#include <string>

#include "autotour/core/enum_names.h"

namespace autotour::pipeline {

enum class ExportFormat { kTum, kCsv, kColmap, kNerfstudio, kOpen3d, kBlender };
inline constexpr EnumName<ExportFormat> kExportFormatNames[] = {
    {ExportFormat::kTum, "tum"},       {ExportFormat::kCsv, "csv"},
    {ExportFormat::kColmap, "colmap"}, {ExportFormat::kNerfstudio, "nerfstudio"},
    {ExportFormat::kOpen3d, "open3d"}, {ExportFormat::kBlender, "blender"},
};

struct ExportRequest {
  ExportFormat format = ExportFormat::kColmap;
  // colmap, nerfstudio: a directory (new or empty unless force): images/NNNNNN.png and the model
  // (colmap: sparse/0/{cameras,images,points3D}.txt; nerfstudio: transforms.json). tum, csv,
  // open3d (.json), blender (.py): a file (not replaced unless force).
  std::string out;
  bool force = false;
  int width = 0, height = 0;     // of the images; 0: the tour's camera size
  std::size_t points = 100'000;  // colmap's points3D.txt: this many of the scan's (LOD top)
  std::function<void(int done, int total)> on_image;  // after each rendered image
};

struct ExportResult {
  std::string out;
  int poses = 0;
  int images = 0;
  std::size_t points = 0;
};

// Throws InputError for a directory that is not a tour, a tour without steps, a bad size, or an
// output that exists (without force).
ExportResult ExportTour(const std::string& dir, const ExportRequest& request);

}  // namespace autotour::pipeline
