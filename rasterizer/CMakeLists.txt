# sg_rasterizer: CPU tile-based EWA splatting, forward and backward. Plain functions on float
# arrays: no Ceres, no I/O.
file(GLOB SG_RASTERIZER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_rasterizer ${SG_RASTERIZER_SOURCES})
target_include_directories(sg_rasterizer PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sg_rasterizer PRIVATE TBB::tbb)
sg_set_warnings(sg_rasterizer)
