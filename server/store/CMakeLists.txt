# dtstore: jobs and results in one SQLite file. SQL text stays in this folder.
# migrations/*.sql embedded into the binary (the container needs no source tree).
file(GLOB DT_MIGRATION_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/migrations/*.sql)
set(DT_MIGRATIONS_C ${CMAKE_CURRENT_BINARY_DIR}/migrations_embedded.c)
add_custom_command(OUTPUT ${DT_MIGRATIONS_C}
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/migrations -DOUT=${DT_MIGRATIONS_C}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${DT_MIGRATION_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding SQL migrations")
add_library(dtstore STATIC store.c store_studies.c ${DT_MIGRATIONS_C})
target_include_directories(dtstore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtstore PUBLIC dtsrvutil PkgConfig::SQLITE3 PkgConfig::ZLIB Threads::Threads)
