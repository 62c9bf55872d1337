# One ctest executable per module (tests mirror the modules). Each subfolder adds its own.
foreach(sub core api render server)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
