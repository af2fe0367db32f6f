# web/: the browser viewer bailando-server serves at / (--http_listen; --web_root overrides where
# the files are). The page and the three.js files it imports (the npm package pinned by
# package-lock.json, installed into node_modules by scripts/install-deps.sh's `npm ci`) are copied
# into <build>/share/bailando/web, the server's default web root in a build tree
# (<directory of the binary>/../share/bailando/web), and installed to the same place under the
# prefix. Target `bailando-web` (part of the default build and a dependency of bailando-server)
# re-copies whatever changed.
set(BAILANDO_THREE_DIR "${PROJECT_SOURCE_DIR}/node_modules/three" CACHE PATH
    "The three npm package the web viewer vendors (npm ci)")
set(web_out "${CMAKE_BINARY_DIR}/share/bailando/web")

# What the page imports: three.module.js pulls in three.core.js; OrbitControls imports only
# 'three' (the page's import map). LICENSE: three.js is MIT, its notice travels with the copy.
set(three_files build/three.module.js build/three.core.js examples/jsm/controls/OrbitControls.js
    LICENSE)

# The pinned version, from the lock file; node_modules must hold exactly that one.
file(READ "${PROJECT_SOURCE_DIR}/package-lock.json" lock_json)
string(JSON three_pinned GET "${lock_json}" packages node_modules/three version)
set(three_installed "")
if(EXISTS "${BAILANDO_THREE_DIR}/package.json")
  file(READ "${BAILANDO_THREE_DIR}/package.json" three_json)
  string(JSON three_installed GET "${three_json}" version)
endif()
if(NOT three_installed STREQUAL three_pinned)
  if(three_installed STREQUAL "")
    set(three_found "is missing")
  else()
    set(three_found "is version ${three_installed}")
  endif()
  message(FATAL_ERROR
    "The web viewer needs three ${three_pinned} (package-lock.json) in ${BAILANDO_THREE_DIR}, "
    "which ${three_found}. Run scripts/install-deps.sh (it runs `npm ci`), or configure with "
    "-DBAILANDO_BUILD_WEB=OFF to build without the page.")
endif()
foreach(f IN LISTS three_files)
  if(NOT EXISTS "${BAILANDO_THREE_DIR}/${f}")
    message(FATAL_ERROR "The web viewer needs ${BAILANDO_THREE_DIR}/${f}; run `npm ci`.")
  endif()
endforeach()
# Re-configure when the lock file or the installed package changes.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  "${PROJECT_SOURCE_DIR}/package-lock.json" "${BAILANDO_THREE_DIR}/package.json")

file(GLOB page_files CONFIGURE_DEPENDS RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}"
  "${CMAKE_CURRENT_SOURCE_DIR}/*.html" "${CMAKE_CURRENT_SOURCE_DIR}/*.js"
  "${CMAKE_CURRENT_SOURCE_DIR}/*.css" "${CMAKE_CURRENT_SOURCE_DIR}/*.svg"
  "${CMAKE_CURRENT_SOURCE_DIR}/*.png")

set(web_outputs "")
function(bailando_web_copy source destination)
  add_custom_command(OUTPUT "${destination}"
    COMMAND ${CMAKE_COMMAND} -E copy_if_different "${source}" "${destination}"
    DEPENDS "${source}" VERBATIM)
  set(web_outputs ${web_outputs} "${destination}" PARENT_SCOPE)
endfunction()
foreach(f IN LISTS page_files)
  bailando_web_copy("${CMAKE_CURRENT_SOURCE_DIR}/${f}" "${web_out}/${f}")
endforeach()
foreach(f IN LISTS three_files)
  bailando_web_copy("${BAILANDO_THREE_DIR}/${f}" "${web_out}/vendor/three/${f}")
endforeach()

add_custom_target(bailando-web ALL DEPENDS ${web_outputs})
add_dependencies(bailando-server bailando-web)

install(DIRECTORY "${web_out}/" DESTINATION ${CMAKE_INSTALL_DATADIR}/bailando/web
  COMPONENT runtime)
