#!/usr/bin/env bash
# Time and peak memory per rank of the distributed backend on this machine
# (docs/mpi.md quotes the figures): a 1e5-dof solid (80 x 20 x 20 bricks)
# and a 1e6-dof rod, 10 modes, each on 1 and 2 ranks (MUMPS, one BLAS thread
# per rank), next to the one-process library (flexinv_compute, AUTO backend:
# CHOLMOD for the solid, banded for the rod) on one BLAS thread. About eight
# minutes on 2 cores, most of it the rod on 2 ranks (MUMPS' solve phase on a
# chain, see docs/mpi.md). The load average is printed: other work on the
# machine changes the times.
#   usage: bench/mpi_scaling.sh [BUILD_DIR]    (default build-mpi; configured
#          with -DFLEXINV_WITH_SLEPC=ON, e.g. by ./tools/quickstart.sh mpi)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-mpi}
exe=$build/bench/mpi_scaling
if [ ! -x "$exe" ]; then
  echo "mpi_scaling: $exe not built (configure with -DFLEXINV_WITH_SLEPC=ON)" >&2
  exit 1
fi
mpirun=(mpirun)
if mpirun --version 2>&1 | grep -q "Open MPI"; then
  mpirun+=(--allow-run-as-root)
fi
echo "# $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo), load $(cut -d' ' -f1-3 /proc/loadavg)"
for model in "brick 80 20 20 10" "rod 1000000 10"; do
  # shellcheck disable=SC2086 # the model words are separate arguments
  {
    echo "## $model: one process, 1 BLAS thread"
    env OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 "$exe" single $model
    for np in 1 2; do
      echo "## $model: $np rank(s), slepc + mumps, 1 BLAS thread per rank"
      env OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 "${mpirun[@]}" -np "$np" "$exe" $model
    done
    echo "# load $(cut -d' ' -f1-3 /proc/loadavg)"
  }
done
