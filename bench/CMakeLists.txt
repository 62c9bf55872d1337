# Benchmarks (not tests): built with the project, run by bench/run.sh in Release.
add_executable(core_bench core_bench.c)
target_link_libraries(core_bench PRIVATE dtcore)
