# dthttp: libmicrohttpd, the request routes, the embedded OpenAPI document and web page.
# The OpenAPI document served at /v1/openapi.json, embedded.
set(DT_OPENAPI_C ${CMAKE_CURRENT_BINARY_DIR}/openapi_embedded.c)
add_custom_command(OUTPUT ${DT_OPENAPI_C}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/openapi.json -DOUT=${DT_OPENAPI_C}
          -DNAME=srv_openapi_json -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
  COMMENT "Embedding openapi.json")

# The web page served at / (routes_web.c): web/NAME.EXT -> symbol srv_web_NAME_EXT.
set(DT_WEB_C "")
foreach(f index.html app.js style.css favicon.svg)
  string(MAKE_C_IDENTIFIER "srv_web_${f}" sym)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${sym}.c)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/web/${f} -DOUT=${out}
            -DNAME=${sym} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/${f} ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
    COMMENT "Embedding web/${f}")
  list(APPEND DT_WEB_C ${out})
endforeach()

file(GLOB DT_HTTP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dthttp STATIC ${DT_HTTP_SOURCES} ${DT_OPENAPI_C} ${DT_WEB_C})
target_include_directories(dthttp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# libmicrohttpd is not linked: mhd_lazy.c loads it when the daemon starts (GnuTLS and the rest
# behind it cost every drivetrain command ~5 ms at start). Its header only, and its soname.
target_include_directories(dthttp PRIVATE ${MHD_INCLUDE_DIRS})
target_compile_options(dthttp PRIVATE ${MHD_CFLAGS_OTHER})
dt_soname(DT_MHD_SONAME libmicrohttpd.so.12 "${MHD_LIBRARIES}" "${MHD_LIBRARY_DIRS}")
set_source_files_properties(mhd_lazy.c PROPERTIES
  COMPILE_DEFINITIONS DT_MHD_SONAME="${DT_MHD_SONAME}")
target_link_libraries(dthttp PUBLIC dtqueue dtstore dtplots dtapi dtrender dtutil
  Threads::Threads ${CMAKE_DL_LIBS})
