# sg_losses: the Ceres costs of the stages and the loss plugins, on core/ and the rasterizer.
#   kernels/  the maths of a loss on plain arrays (image losses, contrastive losses)
#   costs/    ceres::CostFunction subclasses with analytic Jacobians
#   plugins/  the registered stage-1 view losses (ViewLoss) and their registry
file(GLOB_RECURSE SG_LOSSES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_losses ${SG_LOSSES_SOURCES})
target_link_libraries(sg_losses PUBLIC sg_core sg_rasterizer Ceres::ceres PRIVATE TBB::tbb)
sg_set_warnings(sg_losses)
# The image losses' window loops vectorise with the machine's SIMD, like the rasterizer (about 2x
# faster than SSE2). Only this file: the Eigen headers of the Ceres costs trip GCC 12's false
# maybe-uninitialized warnings under AVX-512.
if(SG_NATIVE)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/image_losses.cc
                              PROPERTIES COMPILE_OPTIONS -march=native)
  # The prototype contrast's Eigen products and exponentials; GCC 12 warns falsely inside its own
  # AVX-512 intrinsics there.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/contrastive.cc
                              PROPERTIES COMPILE_OPTIONS "-march=native;-Wno-maybe-uninitialized")
endif()
