# libFuzzer targets for every reader (clang only: configure with CC=clang CXX=clang++ and
# -DSG_BUILD_FUZZERS=ON; tests/fuzz/run_fuzzers.sh does it). The readers are compiled once more
# with the fuzzer's coverage instrumentation and ASan + UBSan.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SG_BUILD_FUZZERS needs clang (libFuzzer): CC=clang CXX=clang++")
endif()
set(SG_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
file(GLOB SG_READER_SOURCES ${PROJECT_SOURCE_DIR}/core/io/*.cc ${PROJECT_SOURCE_DIR}/core/config/*.cc)
list(APPEND SG_READER_SOURCES ${PROJECT_SOURCE_DIR}/core/optim/parameter_store.cc ${PROJECT_SOURCE_DIR}/core/camera.cc
            ${PROJECT_SOURCE_DIR}/core/closest_name.cc)
add_library(sg_fuzz_readers STATIC ${SG_READER_SOURCES})
target_include_directories(sg_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(sg_fuzz_readers PUBLIC ${SG_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(sg_fuzz_readers PUBLIC -fsanitize=address,undefined)
target_link_libraries(sg_fuzz_readers PUBLIC Eigen3::Eigen sg_opencv_core sg_opencv_imgproc sg_opencv_imgcodecs
                                             yaml-cpp nlohmann_json::nlohmann_json TBB::tbb)
foreach(target npy colmap_text colmap_binary blender lerf_label text_features ply scannet config
               checkpoint)
  add_executable(fuzz_${target} fuzz_${target}.cc)
  target_link_libraries(fuzz_${target} PRIVATE sg_fuzz_readers)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(fuzz_make_seeds make_seeds.cc)
target_link_libraries(fuzz_make_seeds PRIVATE sg_fuzz_readers)
