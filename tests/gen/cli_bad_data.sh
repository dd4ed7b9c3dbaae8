#!/bin/sh
# Writes the malformed-input set tests/data/cli/bad (run by hand from the
# repository root; never at build time). Each file breaks one rule of the
# readers; tests/data/cli/bad/cases.txt lists the exit code and message
# each must give. The CalculiX files in tests/data/cli/ccx were written by
# ccx 2.20 (Debian calculix-ccx) from cube.inp, and for partial.* / bc.*
# from cube.inp with "*BOUNDARY / 2, 1, 1" before *STEP (bc.inp is that
# deck); unknown, rot, badsti, transform, missing, included and aniso are
# cube.* with one edit each: node 8 renamed 99 in unknown.dof, direction
# 1.1 -> 1.4 in rot.dof, a mangled value on line 3 of badsti.sti, a
# *TRANSFORM in transform.inp, no missing.sti, the *NODE lines moved to
# inc/nodes.inc for included.inp, entry (1,1) of aniso.mas doubled (M no
# longer M_s kron I3). Jobs whose error comes before the matrices are
# read (bc, partial, unknown, rot, transform) carry no .sti and .mas.
set -eu
d=tests/data/cli/bad
mkdir -p "$d"
h='%%%%MatrixMarket matrix coordinate real symmetric'
w() { printf "$2" > "$d/$1"; }
w no_banner.mtx   '%% MatrixMarket matrix coordinate real symmetric\n4 4 1\n1 1 1\n'
w pattern.mtx     '%%%%MatrixMarket matrix coordinate pattern symmetric\n4 4 1\n1 1\n'
w complex.mtx     '%%%%MatrixMarket matrix coordinate complex general\n4 4 1\n1 1 1 0\n'
w skew.mtx        '%%%%MatrixMarket matrix coordinate real skew-symmetric\n4 4 1\n2 1 1\n'
w not_square.mtx  "$h"'\n4 3 1\n1 1 1\n'
w size5.mtx       "$h"'\n5 5 1\n1 1 1\n'
w size_line.mtx   "$h"'\n4 4 x\n1 1 1\n'
w count_short.mtx "$h"'\n%% 7 declared, 6 given\n4 4 7\n1 1 2\n2 1 1\n2 2 4\n3 2 1\n3 3 4\n4 3 1\n%% padding so that the size check passes\n'
w count_long.mtx  "$h"'\n4 4 6\n1 1 2\n2 1 1\n2 2 4\n3 2 1\n3 3 4\n4 3 1\n4 4 2\n'
w row_range.mtx   "$h"'\n4 4 2\n1 1 2\n5 1 1\n'
w row_zero.mtx    "$h"'\n4 4 2\n1 1 2\n0 1 1\n'
w nan.mtx         "$h"'\n4 4 4\n1 1 2\n2 1 1\n2 2 nan\n3 3 1\n'
w inf.mtx         "$h"'\n4 4 4\n1 1 2\n2 1 1\n2 2 -Inf\n3 3 1\n'
w overflow.mtx    "$h"'\n4 4 4\n1 1 2\n2 1 1\n2 2 1e999\n3 3 1\n'
w not_number.mtx  "$h"'\n4 4 4\n1 1 2\n2 1 1\n2 2 2,5\n3 3 1\n'
w fields.mtx      "$h"'\n4 4 2\n1 1 2 7\n2 2 4\n'
w two_fields.mtx  "$h"'\n4 4 2\n1 1\n2 2 4\n%% padding so that the size check passes\n'
w both_triangles.mtx "$h"'\n4 4 3\n1 1 2\n2 1 1\n1 2 1\n'
w unsymmetric.mtx '%%%%MatrixMarket matrix coordinate real general\n%% A(1,2) != A(2,1)\n4 4 4\n1 1 2\n1 2 1\n2 1 1.5\n2 2 4\n'
w huge_nnz.mtx    "$h"'\n4 4 1000000000000\n1 1 1\n'
w huge_n.mtx      '%%%%MatrixMarket matrix array real symmetric\n3037000500 3037000500\n1\n'
w int_frac.mtx    '%%%%MatrixMarket matrix coordinate integer symmetric\n4 4 2\n1 1 2\n2 1 1.5\n'
: > "$d/empty.mtx"
w banner_only.mtx "$h"'\n%% nothing else\n'
w array_extra.mtx '%%%%MatrixMarket matrix array real symmetric\n4 4\n2\n1\n0\n0\n4\n1\n0\n4\n1\n2\n9\n'
w array_two.mtx   '%%%%MatrixMarket matrix array real symmetric\n4 4\n2 1\n0\n0\n4\n1\n0\n4\n1\n2\n'
w overflow_sum.mtx "$h"'\n4 4 2\n1 1 1e308\n1 1 1e308\n'
printf '%%%%MatrixMarket matrix coordinate real symmetric\n4 4 1\n1 1 \0001\n' > "$d/binary.mtx"
# A rod whose last element is missing: node 4 hangs free (K_II singular).
w K_split.mtx     "$h"'\n4 4 6\n1 1 1\n2 1 -1\n2 2 2\n3 2 -1\n3 3 1\n4 4 0\n'
# A negative mass on the diagonal.
w M_negative.mtx  "$h"'\n4 4 7\n1 1 2\n2 1 1\n2 2 4\n3 2 1\n3 3 -4\n4 3 1\n4 4 2\n'
# A basis with 4 rows; the rod clamped at node 1 has 3 interior dofs.
w basis_rows.mtx  '%%%%MatrixMarket matrix array real general\n4 1\n1\n2\n3\n4\n'
w nodes_header.csv 'node,x,y,z\n1,0,0,0\n2,1,0,0\n3,2,0,0\n4,3,0,0\n'
w nodes_fields.csv 'id,x,y,z\n1,0,0,0\n2,1,0\n3,2,0,0\n4,3,0,0\n'
w nodes_dup.csv   'id,x,y,z\n1,0,0,0\n2,1,0,0\n2,2,0,0\n4,3,0,0\n'
w nodes_nan.csv   'id,x,y,z\n1,0,0,0\n2,1,nan,0\n3,2,0,0\n4,3,0,0\n'
w nodes_text.csv  'id,x,y,z\n1,0,0,0\n2,abc,0,0\n3,2,0,0\n4,3,0,0\n'
w nodes_empty.csv 'id,x,y,z\n\n'
w nodes_blank_id.csv 'id,x,y,z\n1,0,0,0\n ,1,0,0\n3,2,0,0\n4,3,0,0\n'
w nodes_space_id.csv 'id,x,y,z\n1,0,0,0\nnode 2,1,0,0\n3,2,0,0\n4,3,0,0\n'
w nodes_five.csv  'id,x,y,z\n1,0,0,0\n2,1,0,0\n3,2,0,0\n4,3,0,0\n5,4,0,0\n'
