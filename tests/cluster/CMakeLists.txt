# Several native `drivetrain serve` nodes on one PostgreSQL (issue 14), no Docker: each test
# starts its own throwaway cluster (scripts/pg-cluster.sh) and its own nodes, and stops them.
# Label "cluster" (run by the test command's ctest; not under the sanitizers). They need the
# PostgreSQL driver (dtstore built with db_pg.c) and Debian's postgresql-15; without either
# they are not added, with a message. One at a time (a resource lock): each runs 2-3 nodes
# on the 2 cores.
get_target_property(DT_CLUSTER_STORE_SOURCES dtstore SOURCES)
string(FIND "${DT_CLUSTER_STORE_SOURCES}" "db_pg.c" DT_CLUSTER_HAS_PG)
if(DT_CLUSTER_HAS_PG GREATER -1 AND EXISTS /usr/lib/postgresql/15/bin/initdb)
  foreach(t exactly_once failover db_restart across_nodes node_id)
    add_test(NAME cluster_${t} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/${t}.sh
             $<TARGET_FILE:drivetrain>)
    set_tests_properties(cluster_${t} PROPERTIES LABELS cluster TIMEOUT 900
                         SKIP_RETURN_CODE 77 RESOURCE_LOCK dt_cluster_nodes)
  endforeach()
  # A node killed and started again at once under the same --node-id: the job it held goes
  # back to the queue when the new process registers (its heartbeat would otherwise renew the
  # dead predecessor's leases for ever; found 2026-12-15 by this test).
  add_test(NAME cluster_failover_same_id COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/failover.sh
           $<TARGET_FILE:drivetrain> same-id)
  set_tests_properties(cluster_failover_same_id PROPERTIES LABELS cluster TIMEOUT 900
                       SKIP_RETURN_CODE 77 RESOURCE_LOCK dt_cluster_nodes)
else()
  message(STATUS "tests/cluster: not added (no PostgreSQL driver in dtstore, or no "
                 "/usr/lib/postgresql/15/bin/initdb)")
endif()
