# The daemon: `drivetrain serve` and what only it needs, in rooms by concern. Only this folder
# sees libmicrohttpd, SQLite and libpq. Targets and their edges (dependencies point inward):
#   dtstore   (store/)   jobs, studies, result sets and nodes in SQLite or PostgreSQL,
#                        migrations                                  -> dtutil, dtproducts
#   dtqueue   (queue/)   the job queue, the worker threads, the heartbeat -> dtstore, dtplots
#   dthttp    (http/)    libmicrohttpd, the routes, the web page     -> dtqueue, dtplots
#   dtserve   (serve.c)  `drivetrain serve`: assembles the daemon    -> all of the above
# The commands that work on files are in ../cli/ and link none of this.
foreach(sub store queue http)
  add_subdirectory(${sub})
endforeach()
add_library(dtserve STATIC serve.c)
target_include_directories(dtserve PRIVATE ${PROJECT_SOURCE_DIR}/cli)
target_link_libraries(dtserve PUBLIC dthttp dtqueue dtstore dtplots dtproducts dtapi dtrender
  dtutil Threads::Threads)
