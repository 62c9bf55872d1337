# The job-request fuzzer (tests/fuzz/): one set of invariants (check_request.c), two drivers.
#   fuzz_replay  - plain main(): replays corpus/ and regressions/ (ctest fuzz_regressions,
#                  label api, so it runs in the ordinary and the ASan builds)
#   fuzz_request - libFuzzer target, only with -DDT_FUZZ=ON and clang (build/fuzz; the
#                  top-level CMakeLists instruments every target with fuzzer-no-link + ASan +
#                  UBSan); tests/fuzz/run.sh runs it for a bounded time.
add_executable(fuzz_replay replay.c check_request.c)
target_link_libraries(fuzz_replay PRIVATE dtapi)
add_test(NAME fuzz_regressions COMMAND fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus
         ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
set_tests_properties(fuzz_regressions PROPERTIES LABELS api TIMEOUT 300)

if(DT_FUZZ)
  add_executable(fuzz_request fuzz_request.c check_request.c)
  target_link_libraries(fuzz_request PRIVATE dtapi)
  target_link_options(fuzz_request PRIVATE -fsanitize=fuzzer)
endif()
