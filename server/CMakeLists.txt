# The drivetrain binary: CLI subcommands and the HTTP daemon. Only this target sees
# libmicrohttpd and SQLite.
file(GLOB DT_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
list(REMOVE_ITEM DT_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.c)
add_library(dtserver STATIC ${DT_SERVER_SOURCES})
target_include_directories(dtserver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtserver PUBLIC dtapi dtrender PkgConfig::MHD PkgConfig::SQLITE3
  Threads::Threads)
target_compile_definitions(dtserver PRIVATE
  DT_MIGRATIONS_DIR="${PROJECT_SOURCE_DIR}/migrations"
  DT_WEB_DIR="${PROJECT_SOURCE_DIR}/server/web")
add_executable(drivetrain main.c)
target_link_libraries(drivetrain PRIVATE dtserver)
