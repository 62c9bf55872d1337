# API tests of `drivetrain serve`: the real daemon over real HTTP (libcurl). Label "server".
# Self mode starts the daemon through docker/entrypoint.sh, as the container does.
# BASE_URL/TOKEN in the environment point them at a running server instead (black box);
# SERVER_RESTART is the command that kill -9s and restarts it for the crash-recovery step.
pkg_check_modules(CURL REQUIRED IMPORTED_TARGET libcurl)
add_executable(test_server test_server.c)
target_include_directories(test_server PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_server PRIVATE PkgConfig::CURL PkgConfig::CJSON PkgConfig::PNG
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

# Unit tests of the plot builder (server/results/plots.c); no daemon, no rendering. Label "api" so
# they also run under ASan + UBSan.
add_executable(test_plots test_plots.c)
target_include_directories(test_plots PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_plots PRIVATE dtresults m)
add_test(NAME plots COMMAND test_plots)
set_tests_properties(plots PROPERTIES LABELS api)

# The diagnostics routes (issue 12) over real HTTP: its own daemon and database. Label "server".
add_executable(test_diag_http test_diag_http.c)
target_include_directories(test_diag_http PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_diag_http PRIVATE PkgConfig::CURL PkgConfig::CJSON m)
target_compile_definitions(test_diag_http PRIVATE DT_BIN="$<TARGET_FILE:drivetrain>"
  _DEFAULT_SOURCE)
add_dependencies(test_diag_http drivetrain)
add_test(NAME server_diag COMMAND test_diag_http)
set_tests_properties(server_diag PROPERTIES LABELS server TIMEOUT 600)

# Studies over HTTP (own daemon, own database): expansion, physics of a depth and a speed
# sweep, reuse counted, fairness and cancel, bad input, kill -9 mid-study. Label "server".
add_executable(test_studies test_studies.c)
target_include_directories(test_studies PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_studies PRIVATE PkgConfig::CURL PkgConfig::CJSON PkgConfig::SQLITE3 m)
target_compile_definitions(test_studies PRIVATE DT_BIN="$<TARGET_FILE:drivetrain>" _DEFAULT_SOURCE)
add_dependencies(test_studies drivetrain)
add_test(NAME server_studies COMMAND test_studies)
set_tests_properties(server_studies PROPERTIES LABELS server TIMEOUT 900)

# SHA-256 of the physics key (server/util/sha256.c); label "api" (also under ASan + UBSan).
add_executable(test_sha256 test_sha256.c)
target_include_directories(test_sha256 PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_sha256 PRIVATE dtsrvutil)
add_test(NAME sha256 COMMAND test_sha256)
set_tests_properties(sha256 PROPERTIES LABELS api)

# Storage faults: the database on a small tmpfs filled up (private mount namespace; root).
add_test(NAME server_diskfull COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_diskfull.sh
         $<TARGET_FILE:drivetrain>)
set_tests_properties(server_diskfull PROPERTIES LABELS server TIMEOUT 300 SKIP_RETURN_CODE 77)

# HTTP hardening (issue 11) over a raw socket: framing, Host/Origin/Content-Type, the request
# target, auth schemes, log escaping, plots after render failures, RSS over random plot sizes
# (fewer under TSan), ill-conditioned modal, cancel past the run. Own daemons. Label "server".
add_executable(test_http test_http.c)
target_include_directories(test_http PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_http PRIVATE PkgConfig::CJSON PkgConfig::PNG m)
target_compile_definitions(test_http PRIVATE DT_BIN="$<TARGET_FILE:drivetrain>" _DEFAULT_SOURCE)
add_dependencies(test_http drivetrain)
add_test(NAME server_http COMMAND test_http)
set_tests_properties(server_http PROPERTIES LABELS server TIMEOUT 900)
