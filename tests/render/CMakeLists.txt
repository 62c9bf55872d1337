# test_render: renders plots, decodes the PNGs with libpng and checks their content.
add_executable(test_render test_render.c)
target_include_directories(test_render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(test_render PRIVATE dtrender PkgConfig::PNG Threads::Threads m)
add_test(NAME test_render COMMAND test_render)
set_tests_properties(test_render PROPERTIES
  LABELS render
  TIMEOUT 300
  ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/../lsan.supp:print_suppressions=0")
