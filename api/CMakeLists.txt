# dtapi: JSON <-> core structs (cJSON). No HTTP, no SQL.
file(GLOB DTAPI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dtapi STATIC ${DTAPI_SOURCES})
target_include_directories(dtapi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtapi PUBLIC dtcore PkgConfig::CJSON PkgConfig::FFTW3 Threads::Threads)
# api_detect's draws (api_detect.c, api_detect_rec.c): one pass over the points per draw.
# As in the core: no errno from libm (sqrt inlines and vectorises), no fused multiply-add
# behind our back (the vector clones of dt_vector.h give the same bits).
set_source_files_properties(api_detect.c api_detect_rec.c api_detect_bank.c PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-ffp-contract=off;$<$<C_COMPILER_ID:GNU>:-fvect-cost-model=dynamic;-Wno-psabi>")
