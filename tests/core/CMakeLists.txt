# Core tests: each checks the code against answers known independently (closed forms,
# conservation of energy, the paper's findings, a converged RK4 reference).
foreach(t test_ode test_model test_spectrum test_physics test_energy test_diag test_diag_sim
          test_stats test_stiff test_told test_chain)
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

# The same core without the AVX2 clones (dt_vector.h), for test_vector_bits.sh.
get_target_property(DT_CORE_SOURCES dtcore SOURCES)
list(TRANSFORM DT_CORE_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/core/)
add_library(dtcore_novec STATIC ${DT_CORE_SOURCES})
target_include_directories(dtcore_novec PUBLIC ${PROJECT_SOURCE_DIR}/core
                           PRIVATE ${LAPACKE_INCLUDE_DIRS})
target_compile_definitions(dtcore_novec PRIVATE DT_NO_VECTOR_CLONES)
target_compile_options(dtcore_novec PRIVATE -fno-math-errno -ffp-contract=off
                       $<$<C_COMPILER_ID:GNU>:-fvect-cost-model=dynamic> ${LAPACKE_CFLAGS_OTHER})
target_link_libraries(dtcore_novec PUBLIC m ${FFTW3_THREADS_LIB} PkgConfig::FFTW3 Threads::Threads ${CMAKE_DL_LIBS})
add_executable(test_record_bits test_record_bits.c)
target_link_libraries(test_record_bits PRIVATE dtcore)
add_executable(test_record_bits_novec test_record_bits.c)
target_link_libraries(test_record_bits_novec PRIVATE dtcore_novec)
add_test(NAME core_test_vector_bits
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_vector_bits.sh
                 $<TARGET_FILE:test_record_bits> $<TARGET_FILE:test_record_bits_novec>)
set_tests_properties(core_test_vector_bits PROPERTIES LABELS core)
add_test(NAME core_test_golden_bits
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_golden_bits.sh
                 $<TARGET_FILE:test_record_bits> ${CMAKE_CURRENT_SOURCE_DIR}/record_bits_aa0.txt)
set_tests_properties(core_test_golden_bits PROPERTIES LABELS core)

# core's object graph (nm): no cycle, params.o a leaf, validation without the modal analysis
# or the LAPACKE loader.
add_test(NAME core_layers COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_layers.sh
         $<TARGET_FILE:dtcore>)
set_tests_properties(core_layers PROPERTIES LABELS core)

# Issue 22's band-limited reference (chain_ref.c: a 40x point-sampled run, its velocity TSA
# differentiated in the order domain) and the measurement chain judged by it. Label
# `reference`, not core: about a minute of 40x runs, kept out of the sanitizer runs.
add_executable(test_chain_ref test_chain_ref.c chain_ref.c)
target_link_libraries(test_chain_ref PRIVATE dtcore)
target_include_directories(test_chain_ref PRIVATE ${PROJECT_SOURCE_DIR}/tests)
foreach(m closed self chain)
  add_test(NAME reference_chain_${m} COMMAND test_chain_ref ${m})
  set_tests_properties(reference_chain_${m} PROPERTIES LABELS reference)
endforeach()
