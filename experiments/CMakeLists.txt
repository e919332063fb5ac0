# sg_sweep: ablation tables (table files, step plans, the local backend, reports).
file(GLOB SG_SWEEP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep/*.cc)
add_library(sg_sweep ${SG_SWEEP_SOURCES})
target_link_libraries(sg_sweep PUBLIC sg_core sg_opencv_core sg_opencv_imgproc
                               PRIVATE nlohmann_json::nlohmann_json yaml-cpp)
sg_set_warnings(sg_sweep)

# sg_cli: the subcommands of `supergseg` (a library, so tests can call them in-process);
# supergseg: the executable.
file(GLOB SG_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
list(REMOVE_ITEM SG_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
add_library(sg_cli ${SG_CLI_SOURCES})
target_link_libraries(sg_cli PUBLIC sg_core sg_pipeline sg_losses sg_clustering sg_sweep gflags
                             PRIVATE nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(sg_cli PRIVATE SG_DEFAULT_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/configs")
sg_set_warnings(sg_cli)

add_executable(supergseg cli/main.cc)
target_link_libraries(supergseg PRIVATE sg_cli)
sg_set_warnings(supergseg)
set_target_properties(supergseg PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

if(SG_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB SG_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cc)
  foreach(src ${SG_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE sg_core sg_rasterizer sg_losses sg_clustering sg_pipeline benchmark::benchmark)
    sg_set_warnings(${name})
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  endforeach()
endif()
