#!/usr/bin/env bash
# One command: error against run time for the dense, banded and sparse
# backends (axial rod and a refined 3D solid). Builds in build-bench, runs
# bench/work_precision, writes
#   bench/out/work_precision.txt   the table (as printed)
#   bench/out/work_precision.png   log-log plot, one panel per model
#   bench/work_precision.sh [--quick] [other work_precision options]
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v gnuplot >/dev/null 2>&1; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gnuplot-nox >/dev/null
fi
cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build-bench -j2 --target work_precision >/dev/null
mkdir -p bench/out
TXT=bench/out/work_precision.txt
PNG=bench/out/work_precision.png
# stdout (the table) to the file and the terminal; progress goes to stderr
build-bench/bench/work_precision "$@" | tee "$TXT"

if gnuplot -e 'set terminal pngcairo' >/dev/null 2>&1; then
  TERMINAL="pngcairo size 1500,650 enhanced font 'Sans,11'"
else
  TERMINAL="png size 1500,650 enhanced"
fi
M=$(awk '$1 == "rod" || $1 == "solid" { print $5; exit }' "$TXT")
ROD_RANGE=$(awk '$1 == "rod" { if (!a) a = $3; b = $3 } END { print a " .. " b }' "$TXT")
SOLID_RANGE=$(awk '$1 == "solid" { if (!a) a = $3; b = $3 } END { print a " .. " b }' "$TXT")
SOLID_REF=$(sed -n 's/^#        from the two finest meshes, \([0-9x]*\) and \([0-9x]*\):.*/\1 and \2/p' "$TXT")
gnuplot <<EOF
set terminal $TERMINAL
set output '$PNG'
set datafile commentschars '#'
set logscale xy
set format x '10^{%L}'
set format y '10^{%L}'
set grid xtics ytics mxtics mytics lc rgb '#dddddd'
set key top right box opaque font ',9' spacing 1.1
set xlabel 'wall time t_{total} = create + compute [s]'
set ylabel 'relative error'
f = '$TXT'
# columns: 1 model, 2 backend, 7 t_total, 12 err_omega1, 13 err_M_of
sel(m, b, c) = (strcol(1) eq m && strcol(2) eq b) ? column(c) : NaN
B = 'dense banded sparse'
array C[3] = ['#1f77b4', '#d62728', '#2ca02c']
set multiplot layout 1,2 title 'flexinv: error against run time, dense / banded / sparse backend (m = $M)' font ',13'
set yrange [1e-14:1e-1]
set title 'axial rod, linear elements, n = $ROD_RANGE (exact: omega_1 = pi/2, M_{of}(0,0) = 2/pi)'
plot for [i=1:3] f using (sel('rod', word(B, i), 7)):(sel('rod', word(B, i), 12)) \
       with linespoints lw 2 dt 1 pt 7 ps 1.0 lc rgb C[i] title word(B, i).': omega_1', \
     for [i=1:3] f using (sel('rod', word(B, i), 7)):(sel('rod', word(B, i), 13)) \
       with linespoints lw 2 dt 2 pt 9 ps 1.1 lc rgb C[i] title word(B, i).': M_{of}(0,0)'
set yrange [1e-5:1e1]
set title '3D solid, trilinear bricks $SOLID_RANGE (vs Richardson limit of $SOLID_REF)'
plot for [i=1:3] f using (sel('solid', word(B, i), 7)):(sel('solid', word(B, i), 12)) \
       with linespoints lw 2 dt 1 pt 7 ps 1.0 lc rgb C[i] title word(B, i).': omega_1', \
     for [i=1:3] f using (sel('solid', word(B, i), 7)):(sel('solid', word(B, i), 13)) \
       with linespoints lw 2 dt 2 pt 9 ps 1.1 lc rgb C[i] title word(B, i).': ||M_{of}(t,1)||'
unset multiplot
EOF
echo "wrote $TXT and $PNG" >&2
