// ScanNet's exported frames as a Dataset (format "scannet"; the files are described in
// core/io/scannet.h). Views are the frames with a finite pose, named by their index; the split is
// the SuperGSeg paper's: frames whose index is a multiple of scene.scannet_train_every (20) train,
// the frames in between are test. The mesh's vertices are the seed points, label-filt/ the
// semantic ground truth (the 20 benchmark classes, through scannetv2-labels.combined.tsv).
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

#include "core/dataset.h"

namespace sg {

// color/, pose/ and intrinsic/ are folders of `root`.
bool IsScanNetExport(const std::filesystem::path& root);

// Fills the views, the split, the seed points, the class map and d->scannet. A frame whose pose
// is not finite is skipped with a one-line notice naming its file; test frames that
// scene.scannet_test_every leaves out are not views at all (a scan has thousands of frames).
void LoadScanNetFrames(const std::filesystem::path& root, const DatasetOptions& options,
                       Dataset* d);

// The view's label-filt image mapped to the 20 classes, at the view's size (nearest neighbour:
// the labels are at the colour frames' full size). Raw ids the tsv lacks are ignored, counted in
// d.scannet->unmapped and mentioned once.
cv::Mat ScanNetSemanticFor(const Dataset& d, int view);

// Lines for DescribeDataset: label ids, depth, mesh.
std::string DescribeScanNetParts(const ScanNetParts& parts);

}  // namespace sg
