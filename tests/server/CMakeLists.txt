# API tests of `drivetrain serve`: the real daemon over real HTTP (libcurl). Label "server".
# Self mode starts the daemon through docker/entrypoint.sh, as the container does.
# BASE_URL/TOKEN in the environment point them at a running server instead (black box);
# SERVER_RESTART is the command that kill -9s and restarts it for the crash-recovery step.
pkg_check_modules(CURL REQUIRED IMPORTED_TARGET libcurl)
# The daemon tests' one harness (harness.h): start on port 0 through --port-file, stop, and a
# libcurl request. tests/lib/serve.sh is its shell twin.
add_library(dttestharness STATIC harness.c)
target_include_directories(dttestharness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dttestharness PUBLIC PkgConfig::CURL)
target_compile_definitions(dttestharness PRIVATE _DEFAULT_SOURCE)
add_executable(test_server test_server.c)
target_include_directories(test_server PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_server PRIVATE dttestharness PkgConfig::CURL PkgConfig::CJSON PkgConfig::PNG
  Threads::Threads m)
target_compile_definitions(test_server PRIVATE DT_BIN="$<TARGET_FILE:drivetrain>"
  DT_ENTRYPOINT="${PROJECT_SOURCE_DIR}/docker/entrypoint.sh" _DEFAULT_SOURCE)
add_dependencies(test_server drivetrain)
add_test(NAME server_api COMMAND test_server)
set_tests_properties(server_api PROPERTIES LABELS server TIMEOUT 900)
# The same suite black-box (BASE_URL/TOKEN/SERVER_RESTART) against a server started natively
# through docker/entrypoint.sh: docker/test.sh's path without Docker. Label "blackbox", so
# it runs in the ordinary build only (not again under TSan).
add_test(NAME server_api_blackbox COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/blackbox.sh
         $<TARGET_FILE:drivetrain> $<TARGET_FILE:test_server>)
set_tests_properties(server_api_blackbox PROPERTIES LABELS blackbox TIMEOUT 900)

# Unit tests of the plot builders and the table of plot kinds (plots/plots*.c); no daemon, no rendering. Label "api" so
# they also run under ASan + UBSan.
add_executable(test_plots test_plots.c)
target_include_directories(test_plots PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_plots PRIVATE dtplots m)
target_compile_definitions(test_plots PRIVATE
  DT_OPENAPI_JSON="${PROJECT_SOURCE_DIR}/server/http/openapi.json")
add_test(NAME plots COMMAND test_plots)
set_tests_properties(plots PROPERTIES LABELS api)

# The diagnostics routes (issue 12) over real HTTP: its own daemon and database. Label "server".
add_executable(test_diag_http test_diag_http.c)
target_include_directories(test_diag_http PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_diag_http PRIVATE dttestharness PkgConfig::CURL PkgConfig::CJSON m)
target_compile_definitions(test_diag_http PRIVATE DT_BIN="$<TARGET_FILE:drivetrain>"
  _DEFAULT_SOURCE)
add_dependencies(test_diag_http drivetrain)
add_test(NAME server_diag COMMAND test_diag_http)
set_tests_properties(server_diag PROPERTIES LABELS server TIMEOUT 600)

# Studies over HTTP (own daemon, own database): expansion, physics of a depth and a speed
# sweep, reuse counted, fairness and cancel, bad input, kill -9 mid-study. Label "server".
add_executable(test_studies test_studies.c)
target_include_directories(test_studies PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_studies PRIVATE dttestharness PkgConfig::CURL PkgConfig::CJSON PkgConfig::SQLITE3 m)
target_compile_definitions(test_studies PRIVATE DT_BIN="$<TARGET_FILE:drivetrain>" _DEFAULT_SOURCE)
add_dependencies(test_studies drivetrain)
add_test(NAME server_studies COMMAND test_studies)
set_tests_properties(server_studies PROPERTIES LABELS server TIMEOUT 900)

# SHA-256 of the physics key (util/sha256.c); label "api" (also under ASan + UBSan).
add_executable(test_sha256 test_sha256.c)
target_include_directories(test_sha256 PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_sha256 PRIVATE dtutil)
add_test(NAME sha256 COMMAND test_sha256)
set_tests_properties(sha256 PROPERTIES LABELS api)

# The start contract (--port-file / DRIVETRAIN_PORT_FILE) that harness.c and tests/lib/serve.sh
# wait on: one line, removed at a clean stop, flag over variable, refused where unwritable.
add_test(NAME server_port_file COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_port_file.sh
         $<TARGET_FILE:drivetrain>)
set_tests_properties(server_port_file PROPERTIES LABELS server TIMEOUT 120)

# Storage faults: the database on a small tmpfs filled up (private mount namespace; root).
add_test(NAME server_diskfull COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_diskfull.sh
         $<TARGET_FILE:drivetrain>)
set_tests_properties(server_diskfull PROPERTIES LABELS server TIMEOUT 300 SKIP_RETURN_CODE 77)

# HTTP hardening (issue 11) over a raw socket: framing, Host/Origin/Content-Type, the request
# target, auth schemes, log escaping, plots after render failures, RSS over random plot sizes
# (fewer under TSan), ill-conditioned modal, cancel past the run. Own daemons. Label "server".
add_executable(test_http test_http.c)
target_include_directories(test_http PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_http PRIVATE dttestharness PkgConfig::CJSON PkgConfig::PNG m)
target_compile_definitions(test_http PRIVATE DT_BIN="$<TARGET_FILE:drivetrain>" _DEFAULT_SOURCE)
add_dependencies(test_http drivetrain)
add_test(NAME server_http COMMAND test_http)
set_tests_properties(server_http PROPERTIES LABELS server TIMEOUT 900)

# PostgreSQL (issue 14): one throwaway cluster for the whole ctest run (scripts/pg-cluster.sh:
# Debian's postgresql-15 as the postgres user, unix socket only), started and stopped by a
# fixture; the tests that use it run through `pg-cluster.sh exec`, which sets
# DRIVETRAIN_TEST_PG to its URL (each test makes a database of its own there). Without libpq
# (no db_pg.c in dtstore) or without the server binaries they run their SQLite half only.
get_target_property(DT_STORE_SOURCES dtstore SOURCES)
string(FIND "${DT_STORE_SOURCES}" "db_pg.c" DT_STORE_HAS_PG)
set(DT_PG_BIN /usr/lib/postgresql/15/bin)
set(DT_PG_CLUSTER ${CMAKE_CURRENT_BINARY_DIR}/pg-cluster)
set(DT_PG_SH ${PROJECT_SOURCE_DIR}/scripts/pg-cluster.sh)
if(DT_STORE_HAS_PG GREATER -1 AND EXISTS ${DT_PG_BIN}/initdb)
  set(DT_PG_TESTS ON)
  add_test(NAME pg_cluster_start COMMAND sh ${DT_PG_SH} start ${DT_PG_CLUSTER})
  add_test(NAME pg_cluster_stop COMMAND sh ${DT_PG_SH} stop ${DT_PG_CLUSTER})
  set_tests_properties(pg_cluster_start PROPERTIES FIXTURES_SETUP pg LABELS "server;blackbox"
                       TIMEOUT 120)
  set_tests_properties(pg_cluster_stop PROPERTIES FIXTURES_CLEANUP pg LABELS "server;blackbox"
                       TIMEOUT 120)
  set(DT_PG_EXEC sh ${DT_PG_SH} exec ${DT_PG_CLUSTER})
else()
  set(DT_PG_TESTS OFF)
  set(DT_PG_EXEC "")
  message(STATUS "tests: no PostgreSQL half (libpq or ${DT_PG_BIN}/initdb missing)")
endif()

# db.h's two drivers (server/store/db_sqlite.c, db_pg.c) against documented behaviour.
add_executable(test_db test_db.c)
target_include_directories(test_db PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_db PRIVATE dtstore m)
target_compile_definitions(test_db PRIVATE _DEFAULT_SOURCE)
add_test(NAME server_db COMMAND ${DT_PG_EXEC} $<TARGET_FILE:test_db>)
set_tests_properties(server_db PROPERTIES LABELS server TIMEOUT 300)
if(DT_PG_TESTS)
  set_tests_properties(server_db PROPERTIES FIXTURES_REQUIRED pg)
endif()

# The store suite (server/store) on both engines, plain C on dtstore: claims exactly once
# under racing threads and nodes, leases, late finishers, cancels across nodes, studies,
# reuse and hand-over. The PostgreSQL half on the fixture's cluster (DRIVETRAIN_TEST_PG).
add_executable(test_store test_store.c)
target_include_directories(test_store PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_store PRIVATE dtstore Threads::Threads m)
target_compile_definitions(test_store PRIVATE _DEFAULT_SOURCE)
add_test(NAME server_store COMMAND ${DT_PG_EXEC} $<TARGET_FILE:test_store>)
set_tests_properties(server_store PROPERTIES LABELS server TIMEOUT 300)
if(DT_PG_TESTS)
  set_tests_properties(server_store PROPERTIES FIXTURES_REQUIRED pg)
endif()

# The API suite black-box (blackbox.sh) against a server whose database is a fresh one on
# the run's PostgreSQL cluster (DT_BLACKBOX_DB=postgresql). Label "blackbox", as the SQLite run.
if(DT_PG_TESTS)
  add_test(NAME server_api_blackbox_pg
           COMMAND ${DT_PG_EXEC} sh ${CMAKE_CURRENT_SOURCE_DIR}/blackbox.sh
                   $<TARGET_FILE:drivetrain> $<TARGET_FILE:test_server>)
  set_tests_properties(server_api_blackbox_pg PROPERTIES LABELS blackbox TIMEOUT 900
                       FIXTURES_REQUIRED pg ENVIRONMENT DT_BLACKBOX_DB=postgresql)
endif()

# Storage faults on PostgreSQL: a tablespace on a small tmpfs filled through the server (its
# own cluster, in a private mount namespace; root). Skipped (77) where that cannot be had.
add_test(NAME server_diskfull_pg COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_diskfull_pg.sh
         $<TARGET_FILE:drivetrain>)
set_tests_properties(server_diskfull_pg PROPERTIES LABELS server TIMEOUT 300 SKIP_RETURN_CODE 77)
# The same with --lease 3: the keeper's rescue of lapsed leases runs every second while the
# storage is full, and (a bookkeeping write, like the heartbeat and the claims) must leave
# the full flag as it is.
add_test(NAME server_diskfull_pg_rescue
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_diskfull_pg.sh $<TARGET_FILE:drivetrain>)
set_tests_properties(server_diskfull_pg_rescue PROPERTIES LABELS server TIMEOUT 300
                     SKIP_RETURN_CODE 77 ENVIRONMENT DT_DISKFULL_LEASE=3)

# The libraries loaded on first use (libpq, libmicrohttpd, LAPACKE, OSMesa): drivetrain links
# none of them, and drivetrain_nolibs (main.c and the four loaders, built here with sonames
# that exist nowhere, and dtcli: the archive's own loaders are never pulled in, every symbol
# of theirs being defined already) shows what a machine without them gets: `run` works, the
# commands that need one exit 1 naming it with dlerror()'s reason. Label "server".
add_executable(drivetrain_nolibs ${PROJECT_SOURCE_DIR}/cli/main.c
  ${PROJECT_SOURCE_DIR}/core/lapacke_lazy.c ${PROJECT_SOURCE_DIR}/render/gl_lazy.c
  ${PROJECT_SOURCE_DIR}/server/http/mhd_lazy.c)
target_compile_definitions(drivetrain_nolibs PRIVATE
  DT_LAPACKE_SONAME="libdt-missing-lapacke.so.3" DT_OSMESA_SONAME="libdt-missing-osmesa.so.8"
  DT_MHD_SONAME="libdt-missing-microhttpd.so.12" DT_PQ_SONAME="libdt-missing-pq.so.5")
target_include_directories(drivetrain_nolibs PRIVATE ${LAPACKE_INCLUDE_DIRS}
  ${OSMESA_INCLUDE_DIRS} ${MHD_INCLUDE_DIRS} ${LIBPQ_INCLUDE_DIRS})
if(DT_STORE_HAS_PG GREATER -1)
  target_sources(drivetrain_nolibs PRIVATE ${PROJECT_SOURCE_DIR}/server/store/pq_lazy.c)
endif()
target_link_libraries(drivetrain_nolibs PRIVATE dtcli dtserve)
add_test(NAME server_lazy_libs COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_lazy_libs.sh
         $<TARGET_FILE:drivetrain> $<TARGET_FILE:drivetrain_nolibs>)
set_tests_properties(server_lazy_libs PROPERTIES LABELS server TIMEOUT 300)
