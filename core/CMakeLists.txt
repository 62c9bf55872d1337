# dtcore: pure C, no I/O, no threads, no globals. Links libm and FFTW3 only. LAPACKE is not
# linked: lapacke_lazy.c loads it on first use (its LAPACK, BLAS and gfortran cost every
# drivetrain command ~3.5 ms at start), its one table written once under pthread_once the only
# global. Its header only, and its soname for dlopen. chain.c plans FFTW transforms during a run
# (the TSA of DIAGNOSTICS.md 8): it turns on FFTW's planner lock once (pthread_once,
# fftw_make_planner_thread_safe, in libfftw3_threads), so plans may be made in any thread.
add_library(dtcore STATIC
  status.c params.c model.c job.c ode.c sim.c chain.c spectrum.c modal.c diag.c tsa.c stats.c lapacke_lazy.c)
target_include_directories(dtcore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(dtcore PRIVATE ${LAPACKE_INCLUDE_DIRS})
target_compile_options(dtcore PRIVATE ${LAPACKE_CFLAGS_OTHER})
dt_soname(DT_LAPACKE_SONAME liblapacke.so.3 "${LAPACKE_LIBRARIES}" "${LAPACKE_LIBRARY_DIRS}")
set_source_files_properties(lapacke_lazy.c PROPERTIES
  COMPILE_DEFINITIONS DT_LAPACKE_SONAME="${DT_LAPACKE_SONAME}")
find_library(FFTW3_THREADS_LIB fftw3_threads REQUIRED)
target_link_libraries(dtcore PUBLIC m ${FFTW3_THREADS_LIB} PkgConfig::FFTW3 Threads::Threads
                      ${CMAKE_DL_LIBS})
# errno from libm is never read here; without it sqrt and friends inline. GCC's -O2 only
# vectorises loops of a known trip count; the integrator's stage loops run over n = 26 known
# at run time, and the dynamic cost model vectorises them (with an epilogue) where -O2 is on.
# -ffp-contract=off: no multiply-add fused behind our back (with -march flags that have FMA),
# so the vector clones (dt_vector.h) and every build give a run the same bits.
target_compile_options(dtcore PRIVATE -fno-math-errno -ffp-contract=off
                       $<$<C_COMPILER_ID:GNU>:-fvect-cost-model=dynamic>)
