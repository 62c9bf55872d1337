# The drivetrain binary: the CLI commands and the HTTP daemon, in rooms by concern. Only this
# folder sees libmicrohttpd and SQLite. Targets and their edges (dependencies point inward):
#   dtsrvutil (util/)    ids, clocks, text buffers, the process's counters
#   dtstore   (store/)   jobs and results in SQLite, migrations      -> dtsrvutil, dtproducts
#   dtproducts (../products/) what a job yields, the run-folder format -> dtapi
#   dtresults (results/) signals/spectra/plots of a job's results    -> dtproducts, dtrender
#   dtqueue   (queue/)   the job queue and the worker threads        -> dtstore, dtresults
#   dthttp    (http/)    libmicrohttpd, the routes, the web page     -> dtqueue, dtresults
#   dtcli     (cli/)     run, modal, params, plot, serve             -> all of the above
#   drivetrain (main.c)  dispatches to the commands                  -> dtcli
foreach(sub util store results queue http cli)
  add_subdirectory(${sub})
endforeach()
add_executable(drivetrain main.c)
target_link_libraries(drivetrain PRIVATE dtcli)
