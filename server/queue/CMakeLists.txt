# dtqueue: the bounded in-memory queue and the worker threads that run jobs from the store.
add_library(dtqueue STATIC queue.c worker.c study_cache.c)
target_include_directories(dtqueue PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtqueue PUBLIC dtstore dtresults dtapi dtsrvutil Threads::Threads)
