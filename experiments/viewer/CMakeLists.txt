# The browser viewer's assets, the files `supergseg view` copies into every page folder:
# index.html and viewer.bundle.js, the sources of src/ bundled by esbuild with three.js and Spark.
# The npm packages are installed from package-lock.json into the build folder (never the source
# tree). Without npm, or when npm cannot reach its registry, the build stops with a message saying
# so; -DSG_BUILD_VIEWER=OFF builds everything else, and `supergseg view` then says the viewer was
# not built.
option(SG_BUILD_VIEWER "Bundle the browser viewer of `supergseg view` (needs npm and its registry)" ON)
set(SG_VIEWER_ASSETS_DIR ${PROJECT_BINARY_DIR}/viewer PARENT_SCOPE)
if(NOT SG_BUILD_VIEWER)
  message(STATUS "viewer: not built (SG_BUILD_VIEWER=OFF); `supergseg view` will report it")
  return()
endif()
find_program(SG_NPM npm)
find_program(SG_NODE node)
if(NOT SG_NPM OR NOT SG_NODE)
  message(FATAL_ERROR "viewer: node and npm are needed to bundle the browser viewer: install them "
                      "(apt-get install nodejs npm; experiments/scripts/build.sh does), or configure "
                      "with -DSG_BUILD_VIEWER=OFF to build without it")
endif()

set(npm_dir ${PROJECT_BINARY_DIR}/viewer-npm)
set(assets ${PROJECT_BINARY_DIR}/viewer)
file(GLOB viewer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.js)
add_custom_command(
  OUTPUT ${npm_dir}/node_modules/.package-lock.json
  COMMAND ${CMAKE_COMMAND} -DNPM=${SG_NPM} -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR} -DDIR=${npm_dir}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/npm_install.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
          ${CMAKE_CURRENT_SOURCE_DIR}/npm_install.cmake
  COMMENT "viewer: npm ci (three.js, Spark, esbuild)")
add_custom_command(
  OUTPUT ${assets}/viewer.bundle.js ${assets}/index.html ${assets}/THIRD_PARTY_LICENSES.txt
  COMMAND ${CMAKE_COMMAND} -E make_directory ${assets}
  COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${npm_dir}/node_modules
          ${npm_dir}/node_modules/.bin/esbuild
          ${CMAKE_CURRENT_SOURCE_DIR}/src/main.js --bundle --format=iife --minify
          --target=es2020 --legal-comments=none --log-level=warning
          --outfile=${assets}/viewer.bundle.js
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/src/index.html ${assets}/index.html
  COMMAND ${CMAKE_COMMAND} -DDIR=${npm_dir} -DOUT=${assets}/THIRD_PARTY_LICENSES.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/licenses.cmake
  DEPENDS ${viewer_sources} ${CMAKE_CURRENT_SOURCE_DIR}/src/index.html
          ${npm_dir}/node_modules/.package-lock.json ${CMAKE_CURRENT_SOURCE_DIR}/licenses.cmake
  COMMENT "viewer: esbuild bundle")
add_custom_target(viewer ALL DEPENDS ${assets}/viewer.bundle.js ${assets}/index.html)
