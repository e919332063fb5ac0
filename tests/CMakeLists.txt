find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB_RECURSE SG_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(sg_tests ${SG_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/test_paths.cc)
target_link_libraries(sg_tests PRIVATE sg_core sg_losses sg_clustering sg_cli GTest::gtest_main
                                       nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(sg_tests PRIVATE
  SG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SG_SHARED_DATA_DEFAULT="${PROJECT_SOURCE_DIR}/../shared/data"
  SG_CLI_PATH="$<TARGET_FILE:supergseg>")
sg_set_warnings(sg_tests)
add_dependencies(sg_tests supergseg)
gtest_discover_tests(sg_tests DISCOVERY_TIMEOUT 60)
