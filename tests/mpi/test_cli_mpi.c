/* SPDX-License-Identifier: MIT */
/*
 * `mpirun -np P flexinv eval ... --backend slepc` against the one-process
 * command on the same files: a block of 10 x 4 x 3 bricks written as
 * Matrix Market + CSV, clamped on its x = 0 face, 8 modes, JSON and MBDyn
 * output. I_o, M_of, M_ff, K_ff and omega of the JSON agree to 1e-10
 * (scaled as in test_mpi.c) for P = 1, 2, 3 and for the iterative inner
 * solver on 2 ranks. A run whose rank 0 fails before the solve (missing
 * file, bad option) ends on every rank with rank 0's exit status and
 * leaves no output file; ctest's timeout catches a rank left waiting.
 */
#include "bodies_model.h"
#include "cli_test.h"

#define TOL 1e-10

static char work[512], model_args[4096];

static int write_model(void)
{
    const int nx = 10, ny = 4, nz = 3;
    const int nn = (nx + 1) * (ny + 1) * (nz + 1);
    double   *xyz = (double *)malloc(sizeof(double) * 3 * (size_t)nn);
    bm_body   hb;
    for (int k = 0; k <= nz; k++) {
        for (int j = 0; j <= ny; j++) {
            for (int i = 0; i <= nx; i++) {
                int id = i + (nx + 1) * (j + (ny + 1) * k);
                xyz[3 * id] = 2.0 * i / nx;
                xyz[3 * id + 1] = 1.0 * j / ny;
                xyz[3 * id + 2] = 0.7 * k / nz;
            }
        }
    }
    if (bm_hex(nx, ny, nz, xyz, 1000.0, 0.3, 1.0, &hb) != 0) {
        free(xyz);
        return -1;
    }
    char p[700];
    int  rc = 0;
    snprintf(p, sizeof p, "%s/M.mtx", work);
    rc |= ct_write_mtx_sym(p, hb.M, hb.N);
    snprintf(p, sizeof p, "%s/K.mtx", work);
    rc |= ct_write_mtx_sym(p, hb.K, hb.N);
    snprintf(p, sizeof p, "%s/nodes.csv", work);
    rc |= ct_write_nodes(p, hb.xyz, hb.n_nodes, NULL);
    int len = snprintf(model_args, sizeof model_args,
                       "--mass %s/M.mtx --stiffness %s/K.mtx --nodes %s/nodes.csv --layout "
                       "ux,uy,uz --modes 8 --boundary ",
                       work, work, work);
    for (int k = 0; k <= nz; k++) {
        for (int j = 0; j <= ny; j++) {
            len += snprintf(model_args + len, sizeof model_args - (size_t)len, "%s%d",
                            (j || k) ? "," : "", (nx + 1) * (j + (ny + 1) * k) + 1);
        }
    }
    bm_body_free(&hb);
    free(xyz);
    return rc;
}

/* Largest scaled difference of the JSON outputs. */
static double json_diff(const jv *a, const jv *b)
{
    const jv    *om = jv_get(b, "omega"), *Io = jv_get(b, "I_o");
    const size_t m = om ? om->n : 0, r = Io ? Io->n : 0;
    double       d = 0.0;
    for (size_t j = 0; j < m; j++) {
        double wa = jv_num(jv_at(jv_get(a, "omega"), j)), wb = jv_num(jv_at(om, j));
        d = fmax(d, fabs(wa - wb) / wb);
        for (size_t i = 0; i < m; i++) {
            const char *keys[2] = {"M_ff", "K_ff"};
            for (int k = 0; k < 2; k++) {
                const jv *A = jv_get(a, keys[k]), *B = jv_get(b, keys[k]);
                double    s = sqrt(fabs(jv_mat(B, i, i) * jv_mat(B, j, j)));
                d = fmax(d, fabs(jv_mat(A, i, j) - jv_mat(B, i, j)) / s);
            }
        }
        for (size_t c = 0; c < r; c++) {
            double s = sqrt(fabs(jv_mat(Io, c, c) * jv_mat(jv_get(b, "M_ff"), j, j)));
            d = fmax(d,
                     fabs(jv_mat(jv_get(a, "M_of"), c, j) - jv_mat(jv_get(b, "M_of"), c, j)) / s);
        }
    }
    for (size_t c = 0; c < r; c++) {
        for (size_t e = 0; e < r; e++) {
            double s = sqrt(fabs(jv_mat(Io, c, c) * jv_mat(Io, e, e)));
            d = fmax(d, fabs(jv_mat(jv_get(a, "I_o"), c, e) - jv_mat(Io, c, e)) / s);
        }
    }
    /* NaN (a missing key) counts as a failure. */
    return d == d && m > 0 && r > 0 ? d : INFINITY;
}

static void distributed(const jv *one, int np, const char *backend)
{
    char out[700], fem[700];
    snprintf(out, sizeof out, "%s/np%d_%s.json", work, np, backend);
    snprintf(fem, sizeof fem, "%s/np%d_%s.fem", work, np, backend);
    int rc = ct_system("%s %s %d %s %s eval %s --backend %s --output %s --mbdyn %s --quiet",
                       FLEXINV_MPIEXEC, FLEXINV_MPIEXEC_NP, np, FLEXINV_MPIEXEC_FLAGS, FLEXINV_CLI,
                       model_args, backend, out, fem);
    CHECK(rc == 0, "np %d --backend %s: exit %d", np, backend, rc);
    jv res;
    if (rc == 0 && jv_load(out, &res) == 0) {
        double d = json_diff(&res, one);
        printf("np %d --backend %-16s JSON against one process: max scaled difference %.2e\n", np,
               backend, d);
        CHECK(d <= TOL, "np %d --backend %s: differs by %.3g", np, backend, d);
        CHECK(ct_exists(fem), "np %d: no MBDyn file", np);
        jv_free(&res);
    } else {
        CHECK(0, "np %d: no JSON %s", np, out);
    }
}

int main(void)
{
    snprintf(work, sizeof work, "%s", FLEXINV_CLI_WORK);
    ct_system("rm -rf '%s' && mkdir -p '%s'", work, work);
    CHECK(write_model() == 0, "model files");
    char one_json[700];
    snprintf(one_json, sizeof one_json, "%s/one.json", work);
    int rc = ct_system("%s eval %s --output %s --quiet", FLEXINV_CLI, model_args, one_json);
    CHECK(rc == 0, "one process: exit %d", rc);
    jv one;
    if (rc != 0 || jv_load(one_json, &one) != 0) {
        return harness_summary("test_cli_mpi");
    }
    for (int np = 1; np <= 3; np++) {
        distributed(&one, np, "slepc");
    }
    distributed(&one, 2, "slepc-iterative");
    jv_free(&one);

    /* Rank 0 fails before the solve: every rank exits with its status. */
    char out[700];
    snprintf(out, sizeof out, "%s/missing.json", work);
    rc = ct_system("%s %s 2 %s %s eval --mass %s/none.mtx --stiffness %s/K.mtx --nodes "
                   "%s/nodes.csv --layout ux,uy,uz --backend slepc --output %s --quiet "
                   "2>/dev/null",
                   FLEXINV_MPIEXEC, FLEXINV_MPIEXEC_NP, FLEXINV_MPIEXEC_FLAGS, FLEXINV_CLI, work,
                   work, work, out);
    CHECK(rc == 3, "missing mass file on 2 ranks: exit %d, want 3", rc);
    CHECK(!ct_exists(out), "a failed run left %s", out);
    rc = ct_system("%s %s 2 %s %s eval %s --level none --backend slepc --output %s 2>/dev/null",
                   FLEXINV_MPIEXEC, FLEXINV_MPIEXEC_NP, FLEXINV_MPIEXEC_FLAGS, FLEXINV_CLI,
                   model_args, out);
    CHECK(rc == 2, "bad option on 2 ranks: exit %d, want 2", rc);
    return harness_summary("test_cli_mpi");
}
