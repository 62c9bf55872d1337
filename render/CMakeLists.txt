# dtrender: arrays in, PNG bytes out (OSMesa + FreeType + libpng). Knows no jobs or HTTP.
file(GLOB DTRENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dtrender STATIC ${DTRENDER_SOURCES})
target_include_directories(dtrender PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtrender PUBLIC PkgConfig::OSMESA PkgConfig::PNG PkgConfig::FREETYPE
  Threads::Threads m)
