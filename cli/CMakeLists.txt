# dtcli: the commands that work on files and folders (run, plot, diagnose, study, modal,
# params). They link products, plots, api, core, render and util, never the daemon's store,
# queue or HTTP (../server/), so a wrong include fails the build.
# The drivetrain binary: main.c dispatches to them and to `serve` (../server/serve.c).
file(GLOB DT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli_*.c)
add_library(dtcli STATIC ${DT_CLI_SOURCES})
target_include_directories(dtcli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtcli PUBLIC dtproducts dtplots dtapi dtrender dtutil Threads::Threads)
add_executable(drivetrain main.c)
target_link_libraries(drivetrain PRIVATE dtcli dtserve)
# build/TYPE/drivetrain, unless the caller chose a folder for every binary
# (CMAKE_RUNTIME_OUTPUT_DIRECTORY, as docker/Dockerfile does).
if(NOT CMAKE_RUNTIME_OUTPUT_DIRECTORY)
  set_target_properties(drivetrain PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()
