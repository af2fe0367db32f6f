# tests/web/: the live WebSocket (GET /v1/live) from Node against the real server on models/demo
# (live_socket_test.mjs: a take, the token, each bad input and its close code, the slot, TLS), and
# the web viewer (web/) in Debian's Chromium through npm puppeteer-core: the test
# starts bailando-server with its HTTP gateway on the tiny fixture model (converted with
# BAILANDO_PYTHON), plays synth120.flac and checks frames, canvas, downloads and errors
# (viewer_test.mjs). ctest cannot build targets: build bailando-server first (it depends on
# bailando-web, the page's copy). Screenshots: <build>/tests/web/web_viewer_test/*.png.
# Missing chromium, node or node_modules fail the test (scripts/install-deps.sh installs them).
find_program(BAILANDO_NODE node)
if(NOT BAILANDO_NODE)
  set(BAILANDO_NODE node)  # the test then fails with "not found", never skips
endif()
if(TARGET bailando-web)
  add_test(NAME web_viewer_test
    COMMAND ${BAILANDO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.mjs
      --server $<TARGET_FILE:bailando-server> --python ${BAILANDO_PYTHON}
      --out ${CMAKE_CURRENT_BINARY_DIR}/web_viewer_test
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web_viewer_test PROPERTIES LABELS web TIMEOUT 300)
  # The page's Live source: Chromium's fake microphone playing a test clip (converted to WAV by
  # ffmpeg at test time), a file played live, Stop and the slot, the token (live_test.mjs).
  # Screenshot: <build>/tests/web/web_live_test/web-viewer-live.png.
  add_test(NAME web_live_test
    COMMAND ${BAILANDO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/live_test.mjs
      --server $<TARGET_FILE:bailando-server> --python ${BAILANDO_PYTHON}
      --out ${CMAKE_CURRENT_BINARY_DIR}/web_live_test
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web_live_test PROPERTIES LABELS web TIMEOUT 300)
endif()
add_test(NAME web_live_socket_test
  COMMAND ${BAILANDO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/live_socket_test.mjs
    --server $<TARGET_FILE:bailando-server> --out ${CMAKE_CURRENT_BINARY_DIR}/web_live_socket_test
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_live_socket_test PROPERTIES LABELS web TIMEOUT 120)
