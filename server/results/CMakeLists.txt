# dtresults: what is served of a job's results, the same for the daemon and the CLI: spectra
# (FFTW planner under one mutex) and the plot builder (render/).
add_library(dtresults STATIC plots.c plots_record.c plots_diag.c spectra.c study_plot.c)
target_include_directories(dtresults PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtresults PUBLIC dtapi dtrender dtsrvutil Threads::Threads)
