# One test program and one ctest entry per source folder, mirrored: tests/<folder>/*_test.cc tests
# <folder>/. Labels: `unit` (seconds; `ctest -L unit`) and `integration` (trains or runs the CLI).
# Fixtures such as a generated synthetic scene are shared between the tests of one program; filter
# inside one with e.g. build/tests/sg_test_core_io --gtest_filter=Ply.*
find_package(GTest REQUIRED)

add_library(sg_test_support STATIC test_paths.cc)
target_link_libraries(sg_test_support PUBLIC GTest::gtest)
target_include_directories(sg_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(sg_test_support PRIVATE
  SG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SG_SHARED_DATA_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/data"
  SG_CLI_PATH="$<TARGET_FILE:supergseg>")
sg_set_warnings(sg_test_support)

# sg_test_folder(FOLDER LABEL LIBRARY...): tests/FOLDER/*_test.cc as one program and ctest entry.
function(sg_test_folder folder label)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  string(REPLACE "/" "_" name "sg_test_${folder}")
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} sg_test_support GTest::gtest_main TBB::tbb
                                        nlohmann_json::nlohmann_json yaml-cpp)
  sg_set_warnings(${name})
  if(folder MATCHES "^experiments")  # runs the CLI executable
    add_dependencies(${name} supergseg)
  endif()
  add_test(NAME ${folder} COMMAND ${name} --gtest_brief=1)
  set_tests_properties(${folder} PROPERTIES LABELS ${label})
endfunction()

sg_test_folder(rasterizer unit sg_rasterizer)
sg_test_folder(core unit sg_core)
sg_test_folder(core/config unit sg_core)
sg_test_folder(core/eval unit sg_core)
sg_test_folder(core/io unit sg_core)
sg_test_folder(core/model unit sg_core)
sg_test_folder(core/optim unit sg_core)
sg_test_folder(core/synthetic unit sg_core)
sg_test_folder(losses/kernels unit sg_losses)
sg_test_folder(losses/costs unit sg_losses)
sg_test_folder(losses/plugins unit sg_losses)
sg_test_folder(clustering unit sg_clustering)
sg_test_folder(experiments/language unit sg_experiments)
sg_test_folder(experiments/pipeline integration sg_experiments)
sg_test_folder(experiments/cli integration sg_experiments)
sg_test_folder(experiments/sweep integration sg_experiments)
sg_test_folder(experiments/viewer integration sg_experiments)

add_executable(sg_test_layering layering_test.cc)
target_link_libraries(sg_test_layering PRIVATE sg_test_support GTest::gtest_main)
sg_set_warnings(sg_test_layering)
add_test(NAME layering COMMAND sg_test_layering --gtest_brief=1)
set_tests_properties(layering PROPERTIES LABELS unit)
