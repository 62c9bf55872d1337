# dtstore: jobs and results in SQLite (one machine) or PostgreSQL (several nodes).
# SQL text stays in this folder. The store's logic (store*.c) speaks db.h; db.c dispatches
# to the drivers (db_engine.h): db_sqlite.c always, db_pg.c when libpq's header is found
# (DT_HAVE_PG; without it srv_db_open refuses a postgresql:// URL with a message saying so).
# migrations/{sqlite,postgresql}/*.sql embedded into the binary (the container needs no
# source tree).
set(DT_MIGRATIONS_C "")
foreach(engine sqlite postgresql)
  if(engine STREQUAL "sqlite")
    set(name srv_migrations_sqlite)
  else()
    set(name srv_migrations_pg)
  endif()
  file(GLOB files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/migrations/${engine}/*.sql)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/migrations_${engine}.c)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/migrations/${engine} -DNAME=${name}
            -DOUT=${out} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
    DEPENDS ${files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
    COMMENT "Embedding ${engine} migrations")
  list(APPEND DT_MIGRATIONS_C ${out})
endforeach()

option(DT_POSTGRESQL "Build the PostgreSQL driver when libpq is found" ON)
set(DT_STORE_SOURCES status.c store_pool.c store_jobs.c store_results.c store_codec.c store_studies.c store_nodes.c db.c db_sqlite.c)
if(DT_POSTGRESQL AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/db_pg.c)
  pkg_check_modules(LIBPQ IMPORTED_TARGET libpq)
endif()
add_library(dtstore STATIC ${DT_STORE_SOURCES} ${DT_MIGRATIONS_C})
target_include_directories(dtstore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtstore PUBLIC dtutil PkgConfig::SQLITE3 PkgConfig::ZLIB Threads::Threads)
# srv_store_succeed_products reads a job's products (products/ never sees the store)
target_link_libraries(dtstore PRIVATE dtproducts)
# libpq is not linked: pq_lazy.c loads it on the first PostgreSQL open (OpenSSL, Kerberos,
# LDAP and SASL behind it cost every drivetrain command ~13 ms at start). Its header only, and
# its soname for dlopen.
if(LIBPQ_FOUND)
  target_sources(dtstore PRIVATE db_pg.c pq_lazy.c)
  target_compile_definitions(dtstore PRIVATE DT_HAVE_PG)
  target_include_directories(dtstore PRIVATE ${LIBPQ_INCLUDE_DIRS})
  target_compile_options(dtstore PRIVATE ${LIBPQ_CFLAGS_OTHER})
  dt_soname(DT_PQ_SONAME libpq.so.5 "${LIBPQ_LIBRARIES}" "${LIBPQ_LIBRARY_DIRS}")
  set_source_files_properties(pq_lazy.c PROPERTIES
    COMPILE_DEFINITIONS DT_PQ_SONAME="${DT_PQ_SONAME}")
  target_link_libraries(dtstore PUBLIC ${CMAKE_DL_LIBS})
  message(STATUS "dtstore: PostgreSQL driver (libpq ${LIBPQ_VERSION}, loaded on first use)")
else()
  message(STATUS "dtstore: no PostgreSQL driver (DT_POSTGRESQL=${DT_POSTGRESQL}, libpq or db_pg.c missing)")
endif()
