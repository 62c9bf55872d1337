# dtapi: JSON <-> core structs (cJSON). No HTTP, no SQL.
file(GLOB DTAPI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dtapi STATIC ${DTAPI_SOURCES})
target_include_directories(dtapi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtapi PUBLIC dtcore PkgConfig::CJSON PkgConfig::FFTW3 Threads::Threads)
