# The drivetrain binary: CLI subcommands and the HTTP daemon. Only this target sees
# libmicrohttpd and SQLite.
file(GLOB DT_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
list(REMOVE_ITEM DT_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.c)

# migrations/*.sql embedded into the binary (the container needs no source tree).
file(GLOB DT_MIGRATION_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/migrations/*.sql)
set(DT_MIGRATIONS_C ${CMAKE_CURRENT_BINARY_DIR}/migrations_embedded.c)
add_custom_command(OUTPUT ${DT_MIGRATIONS_C}
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/migrations -DOUT=${DT_MIGRATIONS_C}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${DT_MIGRATION_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding SQL migrations")

# The OpenAPI document served at /v1/openapi.json, embedded the same way.
set(DT_OPENAPI_C ${CMAKE_CURRENT_BINARY_DIR}/openapi_embedded.c)
add_custom_command(OUTPUT ${DT_OPENAPI_C}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/openapi.json -DOUT=${DT_OPENAPI_C}
          -DNAME=srv_openapi_json -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
  COMMENT "Embedding openapi.json")

# The web page served at / (routes_web.c): server/web/NAME.EXT -> symbol srv_web_NAME_EXT.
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

add_library(dtserver STATIC ${DT_SERVER_SOURCES} ${DT_MIGRATIONS_C} ${DT_OPENAPI_C}
  ${DT_WEB_C})
target_include_directories(dtserver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtserver PUBLIC dtapi dtrender PkgConfig::MHD PkgConfig::SQLITE3
  Threads::Threads)
target_compile_definitions(dtserver PRIVATE
  DT_MIGRATIONS_DIR="${PROJECT_SOURCE_DIR}/migrations"
  DT_WEB_DIR="${PROJECT_SOURCE_DIR}/server/web")
add_executable(drivetrain main.c)
target_link_libraries(drivetrain PRIVATE dtserver)
