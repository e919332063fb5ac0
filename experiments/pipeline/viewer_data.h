// The data of the browser viewer (`supergseg view`), written into the page folder's data/ as
// JavaScript files (a page opened from disk, file://, may run scripts of its folder but not fetch
// files, so each binary array is a base64 string handed to the page's loader):
//
//   data/viewer.js      the manifest: format and version, a run id every data file repeats, each
//                       file's size and FNV-1a checksum, the query settings (relevance negatives,
//                       temperature, selection rule), the grouping (linkage, tau_Hier), the test
//                       views' cameras, the vocabulary's names, and whether queries are possible
//   data/<name>.js      one array each: the scene as a standard 3DGS PLY of the neural Gaussians
//                       decoded at the first training view with superg, instance and part ids (the
//                       same decoding as `--export`'s PLYs; also written as scene.ply beside
//                       index.html for other viewers), per SuperG its instance, part, anchor
//                       count, support, hierarchical feature and float16 language feature, the
//                       parts' graph edges, the float16 vocabulary embeddings, and per test view
//                       the SuperG `supergseg click` picks at every pixel
//
// Without a stage-3 checkpoint or text features the page is written all the same, with queries
// disabled and the reason in the manifest.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

#include "core/config/config.h"
#include "core/dataset.h"

namespace sg {

struct ViewerData {
  int gaussians = 0, superg = 0, instances = 0, parts = 0, vocabulary = 0, views = 0;
  bool queries = false;
  std::string queries_disabled;  // why, when !queries
  size_t bytes = 0;              // of the data files
};

// Reads the run's checkpoints and writes `dir`/data/ and `dir`/scene.ply.
ViewerData WriteViewerData(const Dataset& dataset, const Config& config,
                           const std::filesystem::path& run, const std::filesystem::path& dir);

}  // namespace sg
