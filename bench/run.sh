#!/usr/bin/env bash
# One command: builds flexinv, generates the models, runs flexinv and the
# scipy peer on the same Matrix Market files, prints the table.
#   bench/run.sh [quick]     (quick: the small models only)
set -euo pipefail
cd "$(dirname "$0")/.."
if ! /usr/bin/python3 -c "import scipy" 2>/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-scipy >/dev/null
fi
if [ -n "${FLEXINV_BENCH_BIN:-}" ]; then
  B=$FLEXINV_BENCH_BIN   # an existing build of bench_models
else
  cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build-bench -j2 --target bench_models >/dev/null
  B=build-bench/bench/bench_models
fi
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
W=${BENCH_DIR:-/tmp/flexinv-bench}
LIMIT=${SCIPY_LIMIT:-300}
mkdir -p "$W"
cases=("rod 10000" "rod 100000" "rod 1000000" "rod 10000000" "brick 12 6 6" "brick 24 8 8"
       "brick 40 12 12" "brick 60 16 16" "brick 80 20 20" "brick 100 30 30")
[ "${1:-}" = quick ] && cases=("rod 10000" "rod 100000" "brick 12 6 6" "brick 24 8 8")
printf "%-16s %8s %3s %9s %8s %10s %8s %6s %10s %10s %8s %8s %8s %6s\n" model dofs m "flexinv s" "MB" \
  "scipy s" "MB" ratio "err fx" "err scipy" "bound" "compute" "lower" "c/low"
for c in "${cases[@]}"; do
  set -- $c
  name=$(echo "$c" | tr ' ' '_'); d="$W/$name"; mkdir -p "$d"
  if [ "$1" = rod ]; then $B gen rod "$2" "$d"; m=10; else $B gen brick "$2" "$3" "$4" "$d"; m=20; fi
  fx=$($B run "$d" $m 0)
  sc=$(timeout "$LIMIT" /usr/bin/python3 bench/scipy_peer.py "$d" $m 2>/dev/null || echo "timeout")
  /usr/bin/python3 - "$c" "$fx" "$sc" "$m" "$LIMIT" <<'PY'
import math, sys
c, fx, sc, m, limit = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), int(sys.argv[4]), sys.argv[5]
f = dict(zip(fx[0:-m-1:2], fx[1:-m-1:2])); fom = [float(x) for x in fx[-m:]]
dofs = {"rod": lambda a: int(a[0]) + 1, "brick": lambda a: 3 * (int(a[0]) + 1) * (int(a[1]) + 1) * (int(a[2]) + 1)}
kind, args = c.split()[0], c.split()[1:]
if kind == "rod":
    ref = [(2 * i + 1) * math.pi / 2 for i in range(m)]
else:
    ref = fom  # the most accurate result: flexinv's refined one, with its bound
ef = max(abs(a / b - 1) for a, b in zip(fom, ref))
if sc[0] == "timeout":
    st, sm, rat, es = "over %s s" % limit, "-", "-", "-"
else:
    s = dict(zip(sc[0:4:2], sc[1:4:2])); som = [float(x) for x in sc[5:5 + m]]
    es = "%.2e" % max(abs(a / b - 1) for a, b in zip(som, ref))
    st, sm, rat = "%.3f" % float(s["time"]), s["rss_mb"], "%.1f" % (float(s["time"]) / float(f["time"]))
lo = float(f["lower"])
print("%-16s %8d %3d %9.3f %8s %10s %8s %6s %10s %10s %8s %8.3f %8.3f %6.1f" % (c, dofs[kind](args), m, float(f["time"]), f["rss_mb"], st, sm, rat, "%.2e" % ef if kind == "rod" else "ref", es, f["bound"], float(f["compute"]), lo, float(f["compute"]) / lo))
PY
done
