# sg_core: types, formats, configuration, registries, mask hierarchy, datasets, synthetic scene.
file(GLOB_RECURSE SG_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_core ${SG_CORE_SOURCES})
target_include_directories(sg_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sg_core
  PUBLIC Eigen3::Eigen sg_opencv_core sg_opencv_imgproc sg_opencv_imgcodecs glog::glog
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json TBB::tbb)
sg_set_warnings(sg_core)
