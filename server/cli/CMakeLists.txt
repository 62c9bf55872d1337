# dtcli: the subcommands (run, modal, params, plot) and `serve`, which assembles the daemon.
file(GLOB DT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dtcli STATIC ${DT_CLI_SOURCES})
target_include_directories(dtcli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtcli PUBLIC dthttp dtqueue dtstore dtproducts dtresults dtapi dtrender
  dtsrvutil Threads::Threads)
