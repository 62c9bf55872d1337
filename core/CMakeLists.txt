# dtcore: pure C, no I/O, no threads, no globals. Links libm, FFTW3 and LAPACKE only.
add_library(dtcore STATIC
  status.c params.c model.c ode.c sim.c spectrum.c modal.c diag.c tsa.c stats.c)
target_include_directories(dtcore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtcore PUBLIC m PkgConfig::FFTW3 PkgConfig::LAPACKE)
# errno from libm is never read here; without it sqrt and friends inline. GCC's -O2 only
# vectorises loops of a known trip count; the integrator's stage loops run over n = 26 known
# at run time, and the dynamic cost model vectorises them (with an epilogue) where -O2 is on.
target_compile_options(dtcore PRIVATE -fno-math-errno
                       $<$<C_COMPILER_ID:GNU>:-fvect-cost-model=dynamic>)
