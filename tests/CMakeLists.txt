# One ctest executable per module (tests mirror the modules). Each subfolder adds its own.
foreach(sub core api render server cluster fuzz browser)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()

add_test(NAME readme_params COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/readme_params.sh
         $<TARGET_FILE:drivetrain> ${PROJECT_SOURCE_DIR}/README.md)
set_tests_properties(readme_params PROPERTIES LABELS api)
