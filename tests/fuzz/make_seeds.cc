// Seed corpora for the fuzz targets that real files do not cover: a COLMAP model converted to
// binary, a small 3DGS PLY and a small checkpoint, written by the project's own writers.
//   fuzz_make_seeds SCENE_DIR OUT_DIR   (SCENE_DIR: a synthetic scene, for its COLMAP model)
#include <fstream>
#include <iostream>

#include "core/error.h"
#include "core/io/checkpoint.h"
#include "core/io/colmap.h"
#include "core/io/file.h"
#include "core/io/ply.h"
#include "core/io/scannet.h"
#include "core/optim/parameter_store.h"

namespace fs = std::filesystem;

namespace {

std::string Joined(const fs::path& dir, const std::vector<std::string>& names) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i)
    out += (i ? "\n@@@\n" : "") + sg::ReadFileBytes(dir / names[i]);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: fuzz_make_seeds SCENE_DIR OUT_DIR\n";
    return 2;
  }
  const fs::path scene = argv[1], out = argv[2];
  try {
    const sg::ColmapModel model = sg::ReadColmapText(scene / "sparse" / "0");
    const fs::path bin = out / "tmp_binary";
    sg::WriteColmapBinary(model, bin);
    sg::WriteFileAtomic(out / "colmap_binary" / "synthetic",
                        Joined(bin, {"cameras.bin", "images.bin", "points3D.bin"}));
    fs::remove_all(bin);
    sg::WriteFileAtomic(
        out / "colmap_text" / "synthetic",
        Joined(scene / "sparse" / "0", {"cameras.txt", "images.txt", "points3D.txt"}));

    sg::GaussianCloud cloud;
    cloud.sh_degree = 1;
    for (int i = 0; i < 2; ++i) {
      for (int k = 0; k < 3; ++k) {
        cloud.positions.push_back(0.1f * (i + k));
        cloud.normals.push_back(0);
        cloud.sh_dc.push_back(0.2f * k);
        cloud.log_scales.push_back(-3.0f);
      }
      for (int k = 0; k < 9; ++k) cloud.sh_rest.push_back(0.01f * k);
      cloud.opacity_logits.push_back(1.5f);
      for (float q : {1.0f, 0.0f, 0.0f, 0.0f}) cloud.rotations.push_back(q);
    }
    sg::WriteGaussianPly(out / "ply" / "two_gaussians.ply", cloud);

    sg::ScanNetMesh mesh;
    mesh.points = {{0, 0, 1}, {1, 0.5f, 2}};
    mesh.colors = {{1, 0, 0}, {0, 0.5f, 1}};
    mesh.labels = {1, 39};
    sg::WriteScanNetMesh(out / "scannet" / "scene_vh_clean_2.labels.ply", mesh);
    sg::WriteScanNetMatrix(out / "scannet" / "intrinsic_color.txt", Eigen::Matrix4d::Identity());
    sg::WriteScanNetLabelTsv(out / "scannet" / "labels.tsv", {{1, "wall", 1, "wall"}});

    sg::ParameterStore store;
    store.Add("anchor.position", 2, 3, {0, 1, 2, 3, 4, 5});
    store.AddFilled("decoder.opacity.w0", 3, 2, 0.5);
    store.Companion(0, "adam.m")[1] = 0.25;
    sg::CheckpointInfo info;
    info.stage = 1;
    info.iteration = 7;
    info.metadata["config"] = "stage1:\n  iterations: 7\n";
    sg::WriteCheckpoint(out / "checkpoint" / "small.ckpt", info, store);
  } catch (const sg::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
