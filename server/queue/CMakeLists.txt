# dtqueue: the bounded in-memory queue, the worker threads that run jobs from the store, and
# the node's heartbeat thread (keeper: leases, cancels from other nodes, rescue).
add_library(dtqueue STATIC queue.c worker.c study_cache.c keeper.c)
target_include_directories(dtqueue PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtqueue PUBLIC dtstore dtproducts dtplots dtapi dtutil Threads::Threads)
