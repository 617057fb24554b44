#!/usr/bin/env bash
# Cross-checks `nuc eval` against the independent Python implementation of the issue-3
# metrics (tools/check_metrics.py). Builds nothing itself.
# Usage: tests/check_metrics.sh NUC_BINARY [WORK_DIR]      (PYTHON=... to pick python3)
#
# Cases (all evaluated on the same mesh file by both implementations):
#   1. boustrophedon on saddle-middle (path normals): per-sample n(q) on nuc's samples,
#      then U, C, O, Max, Cost exactly; L, T, poses, spacing to 1e-6.
#   2. the skeleton of saddle-middle written with 3 columns (surface normals) and cut into
#      two segments that share the cut waypoint: the same checks.
#   3. case 1 again with our own 20,000 area-uniform samples against nuc's 20,000:
#      U, C, O, Cost within 4 binomial / sample standard errors (fixed seeds: not flaky).
#   4. a straight line on a flat square whose length L is, in floating point, a hair
#      longer than 2000 h (h = L/2000): T must be 0 and the pose count 2001.
set -u
nuc=${1:?usage: check_metrics.sh NUC_BINARY [WORK_DIR]}
case $nuc in /*) ;; */*) nuc="$PWD/$nuc" ;; esac   # we cd below
work=${2:-}
own_work=0
if [ -z "$work" ]; then work=$(mktemp -d) && own_work=1; fi
py=${PYTHON:-python3}
chk="$(cd "$(dirname "$0")/.." && pwd)/tools/check_metrics.py"
mkdir -p "$work" || exit 2
cd "$work" || exit 2
failures=0

check() {  # check NAME command...
  local name=$1; shift
  if out=$("$@" 2>&1); then
    echo "ok   $name"
  else
    echo "FAIL $name"; echo "$out" | sed 's/^/     /'
    failures=$((failures + 1))
  fi
}
gen() { "$@" >/dev/null || { echo "FAIL generating: $*"; exit 1; }; }

gen "$nuc" surface saddle-middle -o s.obj
gen "$nuc" baseline boustrophedon saddle-middle -r 0.02 -o b.csv
gen "$nuc" skeleton saddle-middle --edge 0.12 -o k.csv
# 3 columns, cut in the middle into two segments sharing the cut waypoint
awk -F, 'NR == 1 { next } { row[NR] = $1 "," $2 "," $3 }
         END { print "x,y,z"; m = int(NR / 2)
               for (i = 2; i <= NR; i++) { print row[i]; if (i == m) { print "# segment"; print row[i] } } }' \
    k.csv > k2.csv
printf 'v -0.15 -0.15 0\nv 0.15 -0.15 0\nv 0.15 0.15 0\nv -0.15 0.15 0\nf 1 2 3\nf 1 3 4\n' > flat.obj
printf 'x,y,z,nx,ny,nz\n-0.1,0,0,0,0,1\n0.144142,0,0,0,0,1\n' > line.csv

per_sample() {  # per_sample MESH PATH
  "$nuc" eval "$1" "$2" -r 0.02 -d 0.01 --seed 3 --json --counts "$2.counts" > "$2.json" || return 1
  "$py" "$chk" "$1" "$2" -r 0.02 -d 0.01 --counts "$2.counts" --nuc-json "$2.json"
}
statistical() {  # statistical MESH PATH
  "$nuc" eval "$1" "$2" -r 0.02 -d 0.01 --samples 20000 --json > "$2.stat.json" || return 1
  "$py" "$chk" "$1" "$2" -r 0.02 -d 0.01 --samples 20000 --seed 11 --nuc-json "$2.stat.json"
}

check "per-sample boustrophedon saddle-middle" per_sample s.obj b.csv
check "per-sample skeleton, 3 columns, 2 segments" per_sample s.obj k2.csv
check "own samples boustrophedon saddle-middle" statistical s.obj b.csv
check "straight line, L a hair above 2000 h (T = 0)" per_sample flat.obj line.csv

if [ "$failures" -gt 0 ]; then echo "$failures check(s) failed (work dir $work)"; exit 1; fi
echo "all metric cross-checks agree"
if [ "$own_work" = 1 ]; then rm -rf "$work"; fi
