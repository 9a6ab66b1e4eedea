# The viewer in a real browser (test_viewer.cjs): Debian's Chromium driven by puppeteer-core, whose
# exact version (package.json, package-lock.json) `npm ci` fetches into build/tests/viewer/npm at
# build time. Without Chromium or puppeteer-core the test says which is missing and is skipped
# (exit 77); scripts/setup installs chromium and npm.
find_program(CAST_NODE node)
if(NOT CAST_NPM OR NOT CAST_NODE)
  message(WARNING "node or npm not found: the viewer's browser test is not added (run scripts/setup)")
  return()
endif()
set(npm_dir ${CMAKE_CURRENT_BINARY_DIR}/npm)
file(MAKE_DIRECTORY ${npm_dir})
add_custom_command(OUTPUT ${npm_dir}/npm-ci.stamp
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${npm_dir}
  COMMAND ${CAST_NPM} ci --no-audit --no-fund --loglevel=error --silent
  COMMAND ${CMAKE_COMMAND} -E touch ${npm_dir}/npm-ci.stamp
  WORKING_DIRECTORY ${npm_dir}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "Fetching puppeteer-core for the viewer's browser test (npm ci)")
add_custom_target(cast_viewer_test_npm ALL DEPENDS ${npm_dir}/npm-ci.stamp)

add_test(NAME viewer_browser
  COMMAND ${CAST_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer.cjs $<TARGET_FILE:cast-server>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/screenshot.png)
set_tests_properties(viewer_browser PROPERTIES
  ENVIRONMENT "NODE_PATH=${npm_dir}/node_modules" SKIP_RETURN_CODE 77 TIMEOUT 300)
