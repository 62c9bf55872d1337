# dtrender: arrays in, PNG bytes out (OSMesa + FreeType + libpng). Knows no jobs or HTTP.
file(GLOB DTRENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dtrender STATIC ${DTRENDER_SOURCES})
target_include_directories(dtrender PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# OSMesa is not linked: gl_lazy.c loads it on the first GL call (it brings LLVM, whose loading
# cost every drivetrain command ~70 ms at start). Its headers only, and its soname for dlopen.
target_include_directories(dtrender PRIVATE ${OSMESA_INCLUDE_DIRS})
dt_soname(DT_OSMESA_SONAME libOSMesa.so.8 "${OSMESA_LIBRARIES}" "${OSMESA_LIBRARY_DIRS}")
set_source_files_properties(gl_lazy.c PROPERTIES
  COMPILE_DEFINITIONS DT_OSMESA_SONAME="${DT_OSMESA_SONAME}")
target_link_libraries(dtrender PUBLIC PkgConfig::PNG PkgConfig::FREETYPE Threads::Threads m
  ${CMAKE_DL_LIBS})

# Benchmark (not a test): times a 20 000-sample time plot and a 10 001-bin spectrum plot.
if(EXISTS ${PROJECT_SOURCE_DIR}/bench/render_bench.c)
  add_executable(render_bench ${PROJECT_SOURCE_DIR}/bench/render_bench.c)
  target_link_libraries(render_bench PRIVATE dtrender)
endif()
