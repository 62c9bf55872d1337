# test_api: request parsing and validation, canonical JSON, result JSON, fast formatter.
# test_cli: drivetrain run / modal end to end (bad input writes nothing; a short job's files).
add_executable(test_api test_api.c)
target_include_directories(test_api PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_api PRIVATE dtapi)
add_test(NAME test_api COMMAND test_api)
set_tests_properties(test_api PROPERTIES LABELS api TIMEOUT 300)

add_test(NAME test_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:drivetrain>
  $<TARGET_FILE:test_api>)
set_tests_properties(test_cli PROPERTIES LABELS api TIMEOUT 300)

# test_api_diag: output.noise parsing, the comparison's kinematics check.
add_executable(test_api_diag test_api_diag.c)
target_include_directories(test_api_diag PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_api_diag PRIVATE dtapi)
add_test(NAME test_api_diag COMMAND test_api_diag)
set_tests_properties(test_api_diag PROPERTIES LABELS api)

# test_api_detect: detection at an SNR (api_detect.h) on synthetic records and TSAs.
add_executable(test_api_detect test_api_detect.c)
target_include_directories(test_api_detect PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_api_detect PRIVATE dtapi)
add_test(NAME test_api_detect COMMAND test_api_detect)
set_tests_properties(test_api_detect PROPERTIES LABELS api)

# test_study: study bodies -> designs (api_study.c).
add_executable(test_study test_study.c)
target_include_directories(test_study PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_study PRIVATE dtapi)
add_test(NAME test_study COMMAND test_study)
set_tests_properties(test_study PROPERTIES LABELS api TIMEOUT 300)

# test_cli_diag: drivetrain run's TSA files, drivetrain diagnose, plot --kind tsa|envelope|order.
add_test(NAME test_cli_diag COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_diag.sh
  $<TARGET_FILE:drivetrain>)
set_tests_properties(test_cli_diag PROPERTIES LABELS api TIMEOUT 300)

# test_cli_safety: run and plot never harm what they did not write (issue 10), as root and as
# uid 65534, devices and mounts in a private mount namespace.
add_test(NAME test_cli_safety COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_safety.sh
  $<TARGET_FILE:drivetrain> $<TARGET_FILE:test_api>)
set_tests_properties(test_cli_safety PROPERTIES LABELS api TIMEOUT 1500)

# test_study_data: a study's table, ranking and curves (api_study_data.c) on made-up summaries.
add_executable(test_study_data test_study_data.c)
target_include_directories(test_study_data PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_study_data PRIVATE dtapi m)
add_test(NAME test_study_data COMMAND test_study_data)
set_tests_properties(test_study_data PROPERTIES LABELS api)

# test_cli_fifo: diagnose and plot refuse (exit 2, at once) what in a run folder is not a
# regular file: a FIFO, a device, a folder (issue 20).
add_test(NAME test_cli_fifo COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_fifo.sh
  $<TARGET_FILE:drivetrain>)
set_tests_properties(test_cli_fifo PROPERTIES LABELS api TIMEOUT 600)

# test_cli_study: drivetrain study writes each job's run folder as it finishes (the same as
# drivetrain run's), and SIGTERM keeps what is done and says so (issue 20).
add_test(NAME test_cli_study COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_study.sh
  $<TARGET_FILE:drivetrain>)
set_tests_properties(test_cli_study PROPERTIES LABELS api TIMEOUT 900 SKIP_RETURN_CODE 77)

# test_products: the job-products layer (jp_make, jp_spectrum_f32) and the run-folder format
# (rundir: job.json, a record's and a spectrum's text) against answers found another way.
add_executable(test_products test_products.c)
target_include_directories(test_products PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_products PRIVATE dtproducts)
add_test(NAME test_products COMMAND test_products)
set_tests_properties(test_products PROPERTIES LABELS api TIMEOUT 300)
