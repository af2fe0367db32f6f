# tests/: GoogleTest suites, one folder per area; `ctest -L quick` runs the fast subset.
find_package(GTest CONFIG REQUIRED)
foreach(area common audio model generation corpus service client train tools)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
