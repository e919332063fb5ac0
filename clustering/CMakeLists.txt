# sg_clustering: SuperG clustering methods and their registry.
file(GLOB SG_CLUSTERING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_clustering ${SG_CLUSTERING_SOURCES})
target_link_libraries(sg_clustering PUBLIC sg_core sg_losses PRIVATE TBB::tbb)
sg_set_warnings(sg_clustering)
# PCL for clustering/vccs.cc, the one file that includes it; its headers as system headers so the
# project's warnings do not apply to them.
target_include_directories(sg_clustering SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(sg_clustering PRIVATE ${PCL_LIBRARIES})
