# dtresults: what is served of a job's results, the same for the daemon and the CLI: spectra
# (products/: the planner under one mutex) and the plot builder (render/).
add_library(dtresults STATIC plots.c plots_record.c plots_diag.c study_plot.c)
target_include_directories(dtresults PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtresults PUBLIC dtproducts dtapi dtrender dtsrvutil Threads::Threads)
