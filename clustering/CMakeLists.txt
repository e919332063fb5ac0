# sg_clustering: SuperG clustering methods and their registry.
file(GLOB SG_CLUSTERING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_clustering ${SG_CLUSTERING_SOURCES})
target_link_libraries(sg_clustering PUBLIC sg_core sg_losses)
sg_set_warnings(sg_clustering)
