# sg_experiments: the top layer. pipeline/ (the stages, fit-gaussians, query, click, evaluation and
# reports), language/ (the stage-3 language methods and their registry), sweep/ (ablation tables,
# local and Slurm backends) and cli/ (the subcommands of `supergseg`, a library so that tests can
# call them in-process). supergseg: the executable.
file(GLOB SG_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/language/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/sweep/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
list(REMOVE_ITEM SG_EXPERIMENTS_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
add_library(sg_experiments ${SG_EXPERIMENTS_SOURCES})
target_link_libraries(sg_experiments PUBLIC sg_core sg_losses sg_clustering gflags
                                     PRIVATE nlohmann_json::nlohmann_json yaml-cpp TBB::tbb sg_cholmod)
target_compile_definitions(sg_experiments PRIVATE SG_DEFAULT_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/configs")
sg_set_warnings(sg_experiments)

add_subdirectory(viewer)
# Only `view` needs to know where the viewer's assets are built.
set_source_files_properties(cli/view_command.cc PROPERTIES
                            COMPILE_DEFINITIONS SG_VIEWER_ASSETS_DIR="${SG_VIEWER_ASSETS_DIR}")

add_executable(supergseg cli/main.cc)
target_link_libraries(supergseg PRIVATE sg_experiments)
sg_set_warnings(supergseg)
set_target_properties(supergseg PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
if(TARGET viewer)
  add_dependencies(supergseg viewer)
endif()

if(SG_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB SG_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cc)
  foreach(src ${SG_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE sg_experiments benchmark::benchmark)
    sg_set_warnings(${name})
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  endforeach()
endif()
