# dtplots: the plots of a job's results (one table of plot kinds) and of a study's, the same
# for the daemon and the CLI, drawn by render/ from products/ (spectra: the planner under one
# mutex).
add_library(dtplots STATIC plots.c plots_record.c plots_diag.c study_plot.c)
target_include_directories(dtplots PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtplots PUBLIC dtproducts dtapi dtrender dtutil Threads::Threads)
