cmake_minimum_required(VERSION 3.18)
project(supergseg LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# compile_commands.json, for clang-tidy (.ci/style).
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SG_WERROR "Treat warnings in the project's own code as errors" ON)
option(SG_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SG_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SG_BUILD_FUZZERS "Build only the libFuzzer targets of the readers (clang; tests/fuzz/)" OFF)
set(SG_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(SG_NATIVE "Compile the rasterizer for the build machine's CPU (-march=native)" ON)

if(SG_SANITIZE)
  # Debian's libceres is built without ASan; Eigen must then not switch to its own aligned
  # allocator in our code, or matrices freed inside Ceres look like heap overflows.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_compile_options(-fsanitize=${SG_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SG_SANITIZE})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
# Debian ships OpenCVConfig.cmake only in the all-modules libopencv-dev; the three modules used here
# come from their own -dev packages, so they are located directly.
find_path(SG_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs)
  find_library(SG_OPENCV_${module}_LIBRARY opencv_${module} REQUIRED)
  add_library(sg_opencv_${module} UNKNOWN IMPORTED)
  set_target_properties(sg_opencv_${module} PROPERTIES
    IMPORTED_LOCATION ${SG_OPENCV_${module}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${SG_OPENCV_INCLUDE_DIR})
endforeach()
find_package(gflags REQUIRED)
find_package(glog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TBB REQUIRED)
# CHOLMOD (SuiteSparse) for the stage-3 registration solve, through Eigen's CholmodSupport.
# Debian's SuiteSparse 5 ships no CMake config, so it is located directly.
find_path(SG_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(SG_CHOLMOD_LIBRARY cholmod REQUIRED)
add_library(sg_cholmod UNKNOWN IMPORTED)
set_target_properties(sg_cholmod PROPERTIES IMPORTED_LOCATION ${SG_CHOLMOD_LIBRARY}
                                            INTERFACE_INCLUDE_DIRECTORIES ${SG_CHOLMOD_INCLUDE_DIR})
# PCL (the vccs clustering only). Debian 12's PCL config loads VTK, whose targets need MPI's C
# target defined first, and finding that needs the C language.
enable_language(C)
find_package(MPI REQUIRED COMPONENTS C)
find_package(PCL 1.13 REQUIRED COMPONENTS common segmentation)

# Warnings for the project's own targets; dependencies come in as system headers.
function(sg_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Woverloaded-virtual)
  if(SG_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

if(SG_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(rasterizer)
add_subdirectory(core)
add_subdirectory(losses)
add_subdirectory(clustering)
add_subdirectory(experiments)

# The layers run one way: rasterizer -> core -> losses, clustering -> experiments. A library may
# link only the project's libraries below it (tests/layering_test.cc checks the includes too).
set(SG_LAYER_BELOW_sg_rasterizer "")
set(SG_LAYER_BELOW_sg_core sg_rasterizer)
set(SG_LAYER_BELOW_sg_losses sg_rasterizer sg_core)
set(SG_LAYER_BELOW_sg_clustering sg_rasterizer sg_core sg_losses)
foreach(library sg_rasterizer sg_core sg_losses sg_clustering)
  get_target_property(links ${library} LINK_LIBRARIES)
  foreach(link ${links})
    if(link MATCHES "^sg_(rasterizer|core|losses|clustering|experiments)$" AND
       NOT link IN_LIST SG_LAYER_BELOW_${library})
      message(FATAL_ERROR "${library} links ${link}, which is not below it")
    endif()
  endforeach()
endforeach()

if(SG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
