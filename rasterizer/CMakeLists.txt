# sg_rasterizer: CPU tile-based EWA splatting, forward and backward. Plain functions on float
# arrays: no Ceres, no I/O.
file(GLOB SG_RASTERIZER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_rasterizer ${SG_RASTERIZER_SOURCES})
target_include_directories(sg_rasterizer PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sg_rasterizer PRIVATE TBB::tbb)
sg_set_warnings(sg_rasterizer)
# The pixel loops pass GCC vector types by value between inline functions of one file; without
# AVX(-512) GCC warns that such calls would have another ABI, which matters only across files.
target_compile_options(sg_rasterizer PRIVATE -Wno-psabi)
# The hot path only: its pixel loops vectorise with the machine's widest SIMD. (Elsewhere GCC 12
# reports false maybe-uninitialized warnings inside the AVX-512 intrinsics Eigen uses.)
if(SG_NATIVE)
  target_compile_options(sg_rasterizer PRIVATE -march=native)
endif()
# glibc's vector math library gives the projection 8-lane exp and log (AVX-512 builds only).
find_library(SG_LIBMVEC mvec)
if(SG_LIBMVEC)
  target_link_libraries(sg_rasterizer PRIVATE ${SG_LIBMVEC})
  target_compile_definitions(sg_rasterizer PRIVATE SG_LIBMVEC=1)
endif()
