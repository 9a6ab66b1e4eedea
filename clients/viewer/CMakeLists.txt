# The browser viewer (docs/viewer.md), staged into ${CAST_VIEWER_DIR} for cast-server's /viewer/:
# the page's own files, and three.js from the npm registry (the exact version of package.json and
# package-lock.json, `npm ci` into build/viewer-npm once per lockfile change) copied to vendor/.
# Without npm the page's files are still staged and the build says that three.js is missing
# (scripts/setup installs npm).
set(viewer_sources index.html viewer.css viewer.js plots.js api.js)
set(staged)
foreach(file ${viewer_sources})
  add_custom_command(OUTPUT ${CAST_VIEWER_DIR}/${file}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${file}
            ${CAST_VIEWER_DIR}/${file}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  list(APPEND staged ${CAST_VIEWER_DIR}/${file})
endforeach()

find_program(CAST_NPM npm)
if(CAST_NPM)
  set(npm_dir ${PROJECT_BINARY_DIR}/viewer-npm)
  set(three ${npm_dir}/node_modules/three)
  file(MAKE_DIRECTORY ${npm_dir} ${CAST_VIEWER_DIR}/vendor)
  set(vendored
    ${CAST_VIEWER_DIR}/vendor/three.module.js
    ${CAST_VIEWER_DIR}/vendor/three.core.js
    ${CAST_VIEWER_DIR}/vendor/OrbitControls.js)
  add_custom_command(OUTPUT ${vendored}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/package.json
            ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${npm_dir}
    COMMAND ${CAST_NPM} ci --no-audit --no-fund --loglevel=error --silent
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${three}/build/three.module.js
            ${three}/build/three.core.js ${CAST_VIEWER_DIR}/vendor
    COMMAND ${CMAKE_COMMAND} -E copy_if_different
            ${three}/examples/jsm/controls/OrbitControls.js ${CAST_VIEWER_DIR}/vendor
    WORKING_DIRECTORY ${npm_dir}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
    COMMENT "Fetching three.js for the viewer (npm ci)")
  list(APPEND staged ${vendored})
else()
  message(WARNING "npm not found: the viewer is staged without three.js (run scripts/setup)")
endif()
add_custom_target(cast_viewer ALL DEPENDS ${staged})
