# dtproducts: what a finished job yields (products.c: summary, indicators, float32 records,
# spectra, TSA), made once for the worker, `drivetrain run` and `drivetrain study`; the FFTW
# planner under one mutex and a pool of diagnostics plans (spectra.c); the run folder's
# format, written from the products and read back (rundir.c: the marker, job.json, signals/,
# spectra/, tsa/). Links api/ and core/ only: never the store, HTTP or render.
add_library(dtproducts STATIC products.c rundir.c spectra.c)
target_include_directories(dtproducts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtproducts PUBLIC dtapi Threads::Threads)
