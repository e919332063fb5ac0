# sg_rasterizer: CPU tile-based EWA splatting, forward and backward (rasterizer issue).
# Plain functions on float arrays: no Ceres, no I/O.
add_library(sg_rasterizer INTERFACE)
target_include_directories(sg_rasterizer INTERFACE ${PROJECT_SOURCE_DIR})
