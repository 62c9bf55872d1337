# dtrender: arrays in, PNG bytes out (OSMesa + FreeType + libpng). Knows no jobs or HTTP.
file(GLOB DTRENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dtrender STATIC ${DTRENDER_SOURCES})
target_include_directories(dtrender PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtrender PUBLIC PkgConfig::OSMESA PkgConfig::PNG PkgConfig::FREETYPE
  Threads::Threads m)

# Benchmark (not a test): times a 20 000-sample time plot and a 10 001-bin spectrum plot.
if(EXISTS ${PROJECT_SOURCE_DIR}/bench/render_bench.c)
  add_executable(render_bench ${PROJECT_SOURCE_DIR}/bench/render_bench.c)
  target_link_libraries(render_bench PRIVATE dtrender)
endif()
