# dtutil: clocks, RFC 3339 times, job ids, growable buffers, the process's counters, the
# loader of the libraries opened on first use.
add_library(dtutil STATIC util.c metrics.c sha256.c dl.c)
target_include_directories(dtutil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtutil PUBLIC Threads::Threads m ${CMAKE_DL_LIBS})
