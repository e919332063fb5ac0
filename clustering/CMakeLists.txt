# sg_clustering: SuperG clustering methods and their registry.
file(GLOB SG_CLUSTERING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_clustering ${SG_CLUSTERING_SOURCES})
target_link_libraries(sg_clustering PUBLIC sg_core sg_losses PRIVATE TBB::tbb)
sg_set_warnings(sg_clustering)
# PCL for clustering/vccs.cc, the one file that includes it; its headers as system headers so the
# project's warnings do not apply to them.
target_include_directories(sg_clustering SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(sg_clustering PRIVATE ${PCL_LIBRARIES})
# The clustering network's inner loops vectorise with the machine's SIMD and fused multiply-adds
# (its products run about 5x faster than Eigen's with SSE2). Only this file, which has no Eigen.
if(SG_NATIVE)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/network_kernels.cc
                              PROPERTIES COMPILE_OPTIONS "-march=native;-ffp-contract=fast")
endif()
