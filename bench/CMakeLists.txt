# bench/: Google Benchmark binaries and load generators (not part of the test run).
find_package(benchmark CONFIG REQUIRED)
foreach(area audio model service train)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
