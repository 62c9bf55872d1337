# Benchmarks (not tests): built with the project, run by bench/run.sh in Release.
add_executable(core_bench core_bench.c)
target_link_libraries(core_bench PRIVATE dtcore)
add_executable(diag_bench diag_bench.c)
target_link_libraries(diag_bench PRIVATE dtcore)
# The measurement chain's cost (issue 22): output.anti_alias 1 against 0 in one run, the
# simulation alone and with what a service job or a study point makes after it (jp_make).
add_executable(chain_bench chain_bench.c)
target_link_libraries(chain_bench PRIVATE dtproducts)

# The CVODE peer (bench/solver_bench.c) needs SUNDIALS (Debian: libsundials-dev); without it
# the benchmark is skipped and everything else builds.
find_path(SUNDIALS_CVODE_INCLUDE cvode/cvode.h)
find_library(SUNDIALS_CVODE_LIB sundials_cvode)
find_library(SUNDIALS_NVECSERIAL_LIB sundials_nvecserial)
if(SUNDIALS_CVODE_INCLUDE AND SUNDIALS_CVODE_LIB AND SUNDIALS_NVECSERIAL_LIB)
  add_executable(solver_bench solver_bench.c)
  target_include_directories(solver_bench PRIVATE ${SUNDIALS_CVODE_INCLUDE})
  target_link_libraries(solver_bench PRIVATE dtcore ${SUNDIALS_CVODE_LIB}
                        ${SUNDIALS_NVECSERIAL_LIB})
  # the whole `drivetrain run` it times beside the two solvers
  target_compile_definitions(solver_bench PRIVATE DT_DRIVETRAIN_BIN="$<TARGET_FILE:drivetrain>")
  add_dependencies(solver_bench drivetrain)
else()
  message(STATUS "SUNDIALS CVODE not found: bench/solver_bench (the CVODE peer) is not built")
endif()

# The write phase after the simulation: api_fmt_float beside the formatter it replaced
# (bench/fmt_old.h), and whole `drivetrain run`s (bench/write_bench.c).
add_executable(write_bench write_bench.c)
target_link_libraries(write_bench PRIVATE dtapi)
target_compile_definitions(write_bench PRIVATE DT_DRIVETRAIN_BIN="$<TARGET_FILE:drivetrain>")
add_dependencies(write_bench drivetrain)

# A study's parse and point checks alone (issue 20): bench/study_check_bench.c.
add_executable(study_check_bench study_check_bench.c)
target_link_libraries(study_check_bench PRIVATE dtapi)

# A study's ranking against matched baselines (issue 23): bench/rank_bench.c.
add_executable(rank_bench rank_bench.c)
target_link_libraries(rank_bench PRIVATE dtapi)

# FFT lengths: prime and 7-smooth records through the core's padding, beside FFTW at n.
add_executable(fft_bench fft_bench.c)
target_link_libraries(fft_bench PRIVATE dtcore)

# The store's cost of a study of identical points: bytes per job row and the study's delete
# (bench/store.sh runs it on both engines).
add_executable(store_bench store_bench.c)
target_link_libraries(store_bench PRIVATE dtstore Threads::Threads)
target_compile_definitions(store_bench PRIVATE _DEFAULT_SOURCE)

# GET /v1/compare's computation: detection at 40 dB, K = 32 draws (bench/detect_bench.c).
add_executable(detect_bench detect_bench.c)
target_link_libraries(detect_bench PRIVATE dtapi)
