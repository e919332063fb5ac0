# `npm ci` of the viewer's packages into DIR, with a message that says what to do when it fails.
file(MAKE_DIRECTORY ${DIR})
file(COPY ${SOURCE}/package.json ${SOURCE}/package-lock.json DESTINATION ${DIR})
execute_process(COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error
                WORKING_DIRECTORY ${DIR} RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "viewer: `npm ci` failed in ${DIR} (is the npm registry reachable? "
                      "npm config get registry names it; a proxy is set with npm config set proxy). "
                      "Configure with -DSG_BUILD_VIEWER=OFF to build without the browser viewer.\n"
                      "${err}")
endif()
