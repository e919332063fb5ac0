find_package(GTest REQUIRED)

file(GLOB_RECURSE SG_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(sg_tests ${SG_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/test_paths.cc)
target_link_libraries(sg_tests PRIVATE sg_core sg_pipeline sg_rasterizer sg_losses sg_clustering sg_cli sg_sweep GTest::gtest_main TBB::tbb
                                       nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(sg_tests PRIVATE
  SG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SG_SHARED_DATA_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/data"
  SG_CLI_PATH="$<TARGET_FILE:supergseg>")
sg_set_warnings(sg_tests)
add_dependencies(sg_tests supergseg)
# One process for the whole suite: fixtures such as the generated synthetic scene are shared
# between the tests of a suite. Filter with ./build/tests/sg_tests --gtest_filter=...
add_test(NAME sg_tests COMMAND sg_tests --gtest_brief=1)
