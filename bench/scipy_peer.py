"""The peer a user would otherwise write: scipy eigsh with sigma = 0 on the
interior pencil, then the same invariant products in numpy. Reads the
files bench_models wrote; prints one line like bench_models run."""
import resource, sys, time
import numpy as np
import scipy.io, scipy.sparse as sp
from scipy.sparse.linalg import eigsh

d, m = sys.argv[1], int(sys.argv[2])
meta = open(d + "/meta.txt").read().split("\n")
layout = meta[0].split()[1].split(",")
bnodes = [int(x) - 1 for x in meta[1].split()[1:]]
K = scipy.io.mmread(d + "/K.mtx").tocsc()
M = scipy.io.mmread(d + "/M.mtx").tocsc()
xyz = np.loadtxt(d + "/nodes.csv", delimiter=",", skiprows=1)[:, 1:]
t0 = time.perf_counter()
nd = len(layout)
n = K.shape[0]
bset = np.zeros(n, bool)
for b in bnodes:
    bset[b * nd:(b + 1) * nd] = True
I = np.nonzero(~bset)[0]
KII = K[I][:, I].tocsc()
MII = M[I][:, I].tocsc()
w, V = eigsh(KII, k=m, M=MII, sigma=0)
order = np.argsort(w)
w, V = w[order], V[:, order]
# rigid map: translations present, rotations about axes with two translations
p = xyz[bnodes[0]]
cols = []
comp = {c: i for i, c in enumerate(layout)}
d_ = xyz - p
for t in range(3):
    name = "u" + "xyz"[t]
    if name in comp:
        c = np.zeros(n); c[comp[name]::nd] = 1.0; cols.append(c)
for a in range(3):
    t1, t2 = (a + 1) % 3, (a + 2) % 3
    n1, n2 = "u" + "xyz"[t1], "u" + "xyz"[t2]
    if n1 in comp and n2 in comp:
        c = np.zeros(n)
        c[comp[n1]::nd] = -d_[:, t2]
        c[comp[n2]::nd] = d_[:, t1]
        cols.append(c)
R = np.array(cols).T
Phi = np.zeros((n, m)); Phi[I] = V
MR = M @ R
Io = R.T @ MR
Mof = MR.T @ Phi
Mff = V.T @ (MII @ V)
Kff = V.T @ (KII @ V)
t = time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print("time %.4f rss_mb %.1f omega %s" % (t, rss, " ".join("%.17g" % x for x in np.sqrt(w))))
