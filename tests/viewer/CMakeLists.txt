# The recording and the replay page, end to end: `hcm demo --record` (a fixture), its file read back with
# @mcap/core, and the page of `hcm view` in headless Chromium. Needs node, viewer/node_modules (npm ci) and
# chromium, which `make` installs.
find_program(HCM_NODE node)
find_program(HCM_CHROMIUM NAMES chromium chromium-browser)
if(NOT HCM_NODE OR NOT EXISTS ${CMAKE_SOURCE_DIR}/viewer/node_modules/@mcap/core)
  message(STATUS "tests/viewer: node or viewer/node_modules missing (npm ci in viewer/): viewer tests not registered")
  return()
endif()
set(HCM_RECORDING ${CMAKE_BINARY_DIR}/viewer-test/demo.mcap)
add_test(NAME viewer.record_demo
  COMMAND ${CMAKE_COMMAND} -E env HCM_BIN=$<TARGET_FILE:hcm> HCM_RECORDING=${HCM_RECORDING}
          bash ${CMAKE_CURRENT_SOURCE_DIR}/record_demo.sh)
set_tests_properties(viewer.record_demo PROPERTIES FIXTURES_SETUP hcm_recording LABELS "viewer" TIMEOUT 300)
add_test(NAME viewer.mcap_readback
  COMMAND ${CMAKE_COMMAND} -E env HCM_RECORDING=${HCM_RECORDING}
          ${HCM_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/mcap_readback.test.mjs)
set_tests_properties(viewer.mcap_readback PROPERTIES FIXTURES_REQUIRED hcm_recording LABELS "viewer" TIMEOUT 120)
if(HCM_CHROMIUM)
  add_test(NAME viewer.browser
    COMMAND ${CMAKE_COMMAND} -E env HCM_BIN=$<TARGET_FILE:hcm> HCM_RECORDING=${HCM_RECORDING}
            HCM_CHROMIUM=${HCM_CHROMIUM} HCM_SCREENSHOT_DIR=${CMAKE_BINARY_DIR}/viewer-test
            ${HCM_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/browser.test.mjs)
  set_tests_properties(viewer.browser PROPERTIES FIXTURES_REQUIRED hcm_recording LABELS "viewer" TIMEOUT 180)
else()
  message(STATUS "tests/viewer: chromium missing: the browser test is not registered")
endif()
