# One ctest executable per module (tests mirror the modules). Each subfolder adds its own.
foreach(sub core api render server cluster fuzz browser)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()

add_test(NAME readme_params COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/readme_params.sh
         $<TARGET_FILE:drivetrain> ${PROJECT_SOURCE_DIR}/docs/reference.md)
set_tests_properties(readme_params PROPERTIES LABELS api)
add_test(NAME readme_signals COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/readme_params.sh
         $<TARGET_FILE:drivetrain> ${PROJECT_SOURCE_DIR}/docs/reference.md --signals)
set_tests_properties(readme_signals PROPERTIES LABELS api)

# The README's and docs' links resolve, and the README's commands name real subcommands and
# options (tests/readme_links.py).
find_program(DT_PYTHON3 python3)
if(DT_PYTHON3)
  add_test(NAME readme_links COMMAND ${DT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/readme_links.py
           $<TARGET_FILE:drivetrain> ${PROJECT_SOURCE_DIR})
  set_tests_properties(readme_links PROPERTIES LABELS api)
endif()
