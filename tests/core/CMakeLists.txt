# Core tests: each checks the code against answers known independently (closed forms,
# conservation of energy, the paper's findings, a converged RK4 reference).
foreach(t test_ode test_model test_spectrum test_physics test_energy test_diag test_diag_sim
          test_stats test_stiff test_told)
  add_executable(${t} ${t}.c)
  target_link_libraries(${t} PRIVATE dtcore)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  add_test(NAME core_${t} COMMAND ${t})
  set_tests_properties(core_${t} PROPERTIES LABELS core)
endforeach()
add_executable(test_accuracy test_accuracy.c)
target_link_libraries(test_accuracy PRIVATE dtcore)
target_include_directories(test_accuracy PRIVATE ${PROJECT_SOURCE_DIR}/tests)
foreach(s healthy local profile both)
  add_test(NAME core_test_accuracy_${s} COMMAND test_accuracy ${s})
  set_tests_properties(core_test_accuracy_${s} PROPERTIES LABELS core)
endforeach()
