# sg_losses: ceres::CostFunction plugins and their registry.
file(GLOB SG_LOSSES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_losses ${SG_LOSSES_SOURCES})
target_link_libraries(sg_losses PUBLIC sg_core sg_rasterizer Ceres::ceres)
sg_set_warnings(sg_losses)
