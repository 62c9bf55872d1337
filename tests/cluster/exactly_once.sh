#!/bin/sh
# Exactly once (issue 14): 2000 short jobs submitted round-robin to 3 nodes of one
# PostgreSQL, each node with one worker claiming from the shared queue. Every job is
# accepted (202), ends succeeded, and was claimed exactly once: attempts = 1 in the store
# (the claim number, +1 per claim). Every node ran some; each node's jobs_done in /v1/nodes
# is the number of jobs the store says it finished, and they add up to 2000.
# The job: the cheapest valid one (2 samples of 2 ms at 1 kHz, ~5 ms of CPU), each with its
# own noise seed so that no two share a physics key (else the later would reuse the
# earlier's results instead of running).
#   exactly_once.sh DRIVETRAIN_BINARY [JOBS]
. "$(dirname "$0")/lib.sh"
N=${2:-2000}
pg_up
say "3 nodes, 1 worker each, $N jobs"
for n in a b c; do node_start "$n" --workers 1 --queue-size $((N + 100)) --lease 5; done

# One curl for all, 8 requests at a time, each to the next node; one status line per job.
cfg="$work/curl.cfg"
: >"$cfg"
i=1
for n in a b c; do eval "port_$n=\$(cat \"\$work/$n.port\")"; done
while [ $i -le "$N" ]; do
  case $((i % 3)) in 0) p=$port_a ;; 1) p=$port_b ;; *) p=$port_c ;; esac
  [ $i = 1 ] || echo next >>"$cfg"
  printf '%s\n' "url = \"http://127.0.0.1:$p/v1/jobs\"" \
    'header = "Content-Type: application/json"' \
    "data = \"{\\\"output\\\":{\\\"duration\\\":0.002,\\\"discard\\\":0,\\\"sample_rate\\\":1000,\\\"noise\\\":{\\\"snr_db\\\":40,\\\"seed\\\":$i}},\\\"label\\\":\\\"eo-$i\\\"}\"" \
    'output = "/dev/null"' 'write-out = "%{http_code}\n"' >>"$cfg"
  i=$((i + 1))
done
t0=$(now)
curl -s --no-progress-meter -Z --parallel-max 8 -K "$cfg" >"$work/codes" || true
echo "   submitted in $(since "$t0") s: $(sort "$work/codes" | uniq -c | tr -s ' \n' ' ')"
[ "$(grep -cx 202 "$work/codes")" = "$N" ] || fail "not every POST answered 202: $(sort "$work/codes" | uniq -c | tr -s ' \n' ' ')"

left() { [ "$(q "SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')")" = 0 ]; }
wait_for 600 "all $N jobs final" left || true
echo "   all final $(since "$t0") s after the first POST"
q "SELECT state, attempts, count(*) FROM jobs GROUP BY 1, 2 ORDER BY 1, 2" | sed 's/^/   state|attempts|jobs: /'
[ "$(q "SELECT count(*) FROM jobs")" = "$N" ] || fail "the store has $(q "SELECT count(*) FROM jobs") jobs, not $N"
bad=$(q "SELECT count(*) FROM jobs WHERE state <> 'succeeded' OR attempts <> 1")
[ "$bad" = 0 ] || fail "$bad job(s) not succeeded, or claimed other than once: $(q "SELECT id, state, attempts, node FROM jobs WHERE state <> 'succeeded' OR attempts <> 1 LIMIT 5" | tr '\n' ' ')"
# Each job's results stored once: one kept record per signal (the primary key would refuse a
# second), and as many records per job as the API lists signals for one of them.
one=$(q "SELECT id FROM jobs ORDER BY seq LIMIT 1")
http GET "$(node_url a)/v1/jobs/$one/signals"
nsig=$(jq_ "$body" "json_array_length(j->'signals')")
bad=$(q "SELECT count(*) FROM jobs j WHERE (SELECT count(*) FROM results r WHERE r.set_seq = j.result_seq AND r.kind = 0) <> $nsig")
[ "$bad" = 0 ] || fail "$bad job(s) without exactly $nsig kept records"

# Work per node: the store's count against /v1/nodes (each node's own counter).
http GET "$(node_url a)/v1/nodes"
[ "$code" = 200 ] || fail "GET /v1/nodes: $code"
total=0
for n in a b c; do
  ran=$(q "SELECT count(*) FROM jobs WHERE node = '$n'")
  done_=$(jq_ "$body" "(SELECT e->>'jobs_done' FROM json_array_elements(j->'nodes') e WHERE e->>'id' = '$n')")
  echo "   node $n: ran $ran (store), jobs_done $done_ (/v1/nodes)"
  [ "$ran" -gt 0 ] || fail "node $n ran no job"
  [ "$done_" = "$ran" ] || fail "node $n: jobs_done $done_ in /v1/nodes, the store says it finished $ran"
  total=$((total + ran))
done
[ "$total" = "$N" ] || fail "the nodes' jobs add up to $total, not $N"
for n in a b c; do node_stop "$n"; done
finish
