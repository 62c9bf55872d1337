#!/bin/sh
# The object graph of libdtcore.a, read from its symbols (nm): an edge A -> B where A.o uses
# a global symbol B.o defines. Checked against the layering core's headers state:
#  - the graph has no cycle (tsort finds none);
#  - params.o is a leaf: it uses no other core object;
#  - validating (dt_model_check in model.o, dt_job_check in job.o) reaches neither modal.o
#    nor lapacke_lazy.o: a program that only validates links no LAPACKE loader.
#   test_layers.sh LIBDTCORE.a
set -eu
ar=$1
work=$(mktemp -d /tmp/dt-layers-XXXXXX)
trap 'rm -rf "$work"' EXIT
status=0
fail() { echo "FAIL: $*"; status=1; }
# "OBJECT TYPE SYMBOL" for every global symbol, defined or not
nm -A -g "$ar" | awk '{ n = split($1, f, ":"); o = f[2]; sub(/\.c\.o$|\.o$/, "", o);
                        if (NF >= 3) print o, $(NF - 1), $NF }' >"$work/syms"
awk '$2 != "U" { def[$3] = $1 } $2 == "U" { use[NR] = $1 " " $3 }
     END { for (i in use) { split(use[i], u, " "); if (u[2] in def && def[u[2]] != u[1])
                              print u[1], def[u[2]] } }' "$work/syms" | sort -u >"$work/edges"
[ -s "$work/edges" ] || fail "no edges read from $ar (nm's output: $(head -3 "$work/syms"))"
grep -q '^sim model$' "$work/edges" || fail "sim -> model missing: the graph is not read right"
if ! tsort "$work/edges" >/dev/null 2>"$work/tsort"; then
  fail "the objects form a cycle: $(cat "$work/tsort")"
fi
awk '$1 == "params" { print $2 }' "$work/edges" >"$work/params_uses"
[ -s "$work/params_uses" ] && fail "params.o uses $(tr '\n' ' ' <"$work/params_uses")(want none)"
# reach FROM: every object FROM reaches
reach() {
  echo "$1" >"$work/reach"
  while :; do
    awk 'NR == FNR { seen[$1] = 1; next } ($1 in seen) && !($2 in seen) { print $2 }' \
      "$work/reach" "$work/edges" | sort -u >"$work/more"
    [ -s "$work/more" ] || break
    cat "$work/more" >>"$work/reach"
  done
  sort -u "$work/reach"
}
for from in model job; do
  r=$(reach $from | tr '\n' ' ')
  case " $r " in *" modal "* | *" lapacke_lazy "*) fail "$from.o reaches $r" ;; esac
  echo "$from.o reaches: $r"
done
[ $status = 0 ] && echo "core objects: $(cut -d' ' -f1 "$work/edges" | sort -u | wc -l) with uses," \
  "$(wc -l <"$work/edges") edges, no cycle"
exit $status
