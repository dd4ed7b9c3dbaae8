/* SPDX-License-Identifier: MIT */
/*
 * Reader of the matrices CalculiX writes for
 *
 *     *STEP
 *     *FREQUENCY, SOLVER=MATRIXSTORAGE
 *     *END STEP
 *
 * What ccx 2.20 writes (checked by running it, see the README):
 * - JOB.sti and JOB.mas: one entry "i j value" a line, 1-based equation
 *   numbers, upper triangle (i <= j) column by column, each column's
 *   diagonal last and written even when zero, 14 significant digits, no
 *   header (so a file without the diagonal of every equation is
 *   truncated, and is refused);
 * - JOB.dof: one line "node.direction" per equation, in equation order
 *   (direction 1, 2, 3 = x, y, z); nodes not attached to any element have
 *   no equations, and dofs fixed by *BOUNDARY (or eliminated by MPCs) are
 *   removed from all three files;
 * - ccx stops after this step.
 *
 * flexinv needs the free-free matrices, so a *BOUNDARY before the end of
 * the MATRIXSTORAGE step is an error (the clamped nodes are named with
 * --boundary instead), and so is a node with only some of its three
 * directions. Coordinates come from the *NODE blocks of JOB.inp
 * (following *INCLUDE); *TRANSFORM and *NODE, SYSTEM=C|S (local dof
 * directions or non-Cartesian input) are refused. Nodes are numbered in
 * the order of their first equation, which is the order of JOB.dof.
 */
#include "cli.h"

#include <ctype.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static char *concat(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    char *s = (char *)malloc(la + lb + 1);
    if (s) {
        memcpy(s, a, la);
        memcpy(s + la, b, lb + 1);
    }
    return s;
}

int cli_ccx_paths_make(const char *job, cli_ccx_paths *p)
{
    memset(p, 0, sizeof *p);
    size_t n = strlen(job);
    char *base = (char *)malloc(n + 1);
    if (!base) {
        return -1;
    }
    memcpy(base, job, n + 1);
    if (n > 4 && strcmp(base + n - 4, ".inp") == 0) {
        base[n - 4] = '\0';
    }
    p->inp = concat(base, ".inp");
    p->dof = concat(base, ".dof");
    p->sti = concat(base, ".sti");
    p->mas = concat(base, ".mas");
    free(base);
    if (!p->inp || !p->dof || !p->sti || !p->mas) {
        cli_ccx_paths_free(p);
        return -1;
    }
    return 0;
}

void cli_ccx_paths_free(cli_ccx_paths *p)
{
    free(p->inp);
    free(p->dof);
    free(p->sti);
    free(p->mas);
    memset(p, 0, sizeof *p);
}

/* ---- JOB.inp -------------------------------------------------------------- */

typedef struct inp_state {
    cli_nodes nodes;       /* every *NODE entry, id as decimal string */
    long long seq;         /* keyword counter across included files */
    int in_node;           /* data lines belong to a *NODE block (an *INCLUDE continues it) */
    long long storage_end; /* seq of the *END STEP closing the MATRIXSTORAGE step, or 0 */
    int in_step, step_is_storage;
    char where_storage[600];
    long long boundary_seq;
    char where_boundary[600]; /* "file:line" of the first *BOUNDARY */
    long long transform_seq;
    char where_transform[600];
} inp_state;

/* Keyword name in upper case with blanks removed ("*END STEP" ->
 * "ENDSTEP"); *params points after the first comma. */
static void keyword(char *line, char *name, size_t cap, char **params)
{
    char *p = line + 1;
    size_t k = 0;
    while (*p && *p != ',') {
        if (!isspace((unsigned char)*p) && k + 1 < cap) {
            name[k++] = (char)toupper((unsigned char)*p);
        }
        p++;
    }
    name[k] = '\0';
    *params = *p == ',' ? p + 1 : p;
}

/* Value of parameter key (upper case, no blanks) in a parameter list, or
 * NULL; the value is copied upper-cased unless keep_case. */
static const char *param(const char *params, const char *key, char *val, size_t cap, int keep_case)
{
    const char *p = params;
    while (*p) {
        while (*p == ',' || isspace((unsigned char)*p)) {
            p++;
        }
        char k[64];
        size_t n = 0;
        while (*p && *p != '=' && *p != ',') {
            if (!isspace((unsigned char)*p) && n + 1 < sizeof k) {
                k[n++] = (char)toupper((unsigned char)*p);
            }
            p++;
        }
        k[n] = '\0';
        size_t m = 0;
        if (*p == '=') {
            p++;
            while (*p == ' ' || *p == '\t') {
                p++;
            }
            while (*p && *p != ',') {
                if (m + 1 < cap) {
                    val[m++] = keep_case ? *p : (char)toupper((unsigned char)*p);
                }
                p++;
            }
            while (m > 0 && isspace((unsigned char)val[m - 1])) {
                m--;
            }
        }
        val[m] = '\0';
        if (strcmp(k, key) == 0) {
            return val;
        }
    }
    return NULL;
}

/* ccx accepts Fortran exponents (1.5D3); C needs 1.5E3. */
static int parse_ccx_real(char *tok, double *v, const char **why)
{
    for (char *c = tok; *c; c++) {
        if (*c == 'd' || *c == 'D') {
            *c = 'E';
        }
    }
    return cli_parse_double(tok, v, why);
}

static int read_inp(const char *path, const char *from, int depth, inp_state *st, cli_err *e);

static int node_line(const char *path, const cli_lines *lr, char *line, inp_state *st,
                     cli_err *e)
{
    char *f[8];
    int nf = 0;
    char *p = line;
    for (;;) {
        char *comma = strchr(p, ',');
        if (comma) {
            *comma = '\0';
        }
        if (nf < 8) {
            f[nf++] = cli_trim(p);
        }
        if (!comma) {
            break;
        }
        p = comma + 1;
    }
    while (nf > 0 && !*f[nf - 1]) {
        nf--; /* trailing commas */
    }
    if (nf < 2 || nf > 4) {
        return cli_fail(e, CLI_E_INPUT, "%s:%lld: *NODE line needs 'id, x[, y[, z]]'", path,
                        (long long)lr->line);
    }
    int64_t id = 0;
    const char *why = "must be >= 1";
    if (cli_parse_int64(f[0], &id, &why) != 0 || id < 1) {
        return cli_fail(e, CLI_E_INPUT, "%s:%lld: node number '%s' %s", path, (long long)lr->line,
                        f[0], why);
    }
    double x[3] = {0.0, 0.0, 0.0};
    for (int k = 1; k < nf; k++) {
        if (!*f[k]) {
            continue; /* an empty field is 0, as in ccx */
        }
        if (parse_ccx_real(f[k], &x[k - 1], &why) != 0) {
            return cli_fail(e, CLI_E_INPUT, "%s:%lld: coordinate '%s' of node %lld %s", path,
                            (long long)lr->line, f[k], (long long)id, why);
        }
    }
    char ids[32];
    snprintf(ids, sizeof ids, "%lld", (long long)id);
    return cli_nodes_add(&st->nodes, ids, x, lr->line, path, e);
}

/* Path of an *INCLUDE: relative names are tried next to the including
 * file first, then as given (ccx resolves them against its working
 * directory). */
static char *include_path(const char *from, const char *name)
{
    const char *slash = strrchr(from, '/');
    if (name[0] != '/' && slash) {
        size_t d = (size_t)(slash - from) + 1;
        char *s = (char *)malloc(d + strlen(name) + 1);
        if (!s) {
            return NULL;
        }
        memcpy(s, from, d);
        strcpy(s + d, name);
        struct stat sb;
        if (stat(s, &sb) == 0) {
            return s;
        }
        free(s);
    }
    return concat(name, "");
}

/* from: "file:line" of the *INCLUDE that names path, NULL for JOB.inp;
 * a file that cannot be opened is reported there. */
static int read_inp(const char *path, const char *from, int depth, inp_state *st, cli_err *e)
{
    if (depth > 8) {
        return cli_fail(e, CLI_E_INPUT, "%s: *INCLUDE of %s nested deeper than 8 levels", from,
                        path);
    }
    cli_lines lr;
    cli_err oe = {0, ""};
    if (cli_lines_open(&lr, path, &oe)) {
        return from ? cli_fail(e, oe.code, "%s: *INCLUDE: %s", from, oe.msg)
                    : cli_fail(e, oe.code, "%s", oe.msg);
    }
    char *line;
    int rc;
    while ((rc = cli_lines_next(&lr, &line, e)) == 1) {
        char *s = cli_trim(line);
        if (!*s || (s[0] == '*' && s[1] == '*')) {
            continue;
        }
        if (s[0] != '*') {
            if (st->in_node && node_line(path, &lr, s, st, e)) {
                rc = e->code;
                break;
            }
            continue;
        }
        char name[64], val[512], *params;
        keyword(s, name, sizeof name, &params);
        st->seq++;
        /* *INCLUDE is textual: the included lines continue the current block. */
        if (strcmp(name, "INCLUDE") != 0) {
            st->in_node = 0;
        }
        if (strcmp(name, "NODE") == 0) {
            const char *sys = param(params, "SYSTEM", val, sizeof val, 0);
            if (sys && strcmp(sys, "R") != 0) {
                rc = cli_fail(e, CLI_E_INPUT,
                              "%s:%lld: *NODE, SYSTEM=%s is not supported (give Cartesian "
                              "coordinates)",
                              path, (long long)lr.line, sys);
                break;
            }
            if (param(params, "INPUT", val, sizeof val, 1)) {
                rc = cli_fail(e, CLI_E_INPUT,
                              "%s:%lld: *NODE, INPUT= is not supported (use *INCLUDE)", path,
                              (long long)lr.line);
                break;
            }
            st->in_node = 1;
        } else if (strcmp(name, "INCLUDE") == 0) {
            const char *inc = param(params, "INPUT", val, sizeof val, 1);
            if (!inc || !*inc) {
                rc = cli_fail(e, CLI_E_INPUT, "%s:%lld: *INCLUDE without INPUT=", path,
                              (long long)lr.line);
                break;
            }
            char *ip = include_path(path, inc);
            if (!ip) {
                rc = cli_fail(e, CLI_E_INPUT, "%s: out of memory", path);
                break;
            }
            char from_here[600];
            snprintf(from_here, sizeof from_here, "%s:%lld", path, (long long)lr.line);
            rc = read_inp(ip, from_here, depth + 1, st, e);
            free(ip);
            if (rc) {
                break;
            }
        } else if (strcmp(name, "BOUNDARY") == 0) {
            if (!st->boundary_seq) {
                st->boundary_seq = st->seq;
                snprintf(st->where_boundary, sizeof st->where_boundary, "%s:%lld", path,
                         (long long)lr.line);
            }
        } else if (strcmp(name, "TRANSFORM") == 0) {
            if (!st->transform_seq) {
                st->transform_seq = st->seq;
                snprintf(st->where_transform, sizeof st->where_transform, "%s:%lld", path,
                         (long long)lr.line);
            }
        } else if (strcmp(name, "STEP") == 0) {
            st->in_step = 1;
            st->step_is_storage = 0;
        } else if (strcmp(name, "FREQUENCY") == 0) {
            const char *solver = param(params, "SOLVER", val, sizeof val, 0);
            if (solver && strcmp(solver, "MATRIXSTORAGE") == 0 && !st->storage_end) {
                st->step_is_storage = 1;
                snprintf(st->where_storage, sizeof st->where_storage, "%s:%lld", path,
                         (long long)lr.line);
            }
        } else if (strcmp(name, "ENDSTEP") == 0) {
            if (st->step_is_storage && !st->storage_end) {
                st->storage_end = st->seq;
            }
            st->in_step = 0;
            st->step_is_storage = 0;
        }
    }
    cli_lines_close(&lr);
    return rc < 0 ? e->code : rc;
}

/* ---- JOB.sti / JOB.mas ------------------------------------------------------ */

/* ccx writes each column's entries above the diagonal, then the diagonal
 * itself (zero or not), for every equation; a file that ends without some
 * diagonal entry was cut short. */
static int read_triplets(const char *path, int64_t neq, const int64_t *dof_of_eq,
                         cli_tripvec *tv, cli_err *e)
{
    unsigned char *diag = (unsigned char *)calloc((size_t)neq, 1);
    if (!diag) {
        return cli_fail(e, CLI_E_INPUT, "%s: out of memory", path);
    }
    cli_lines lr;
    if (cli_lines_open(&lr, path, e)) {
        free(diag);
        return e->code;
    }
    char *line;
    int rc;
    int64_t first_upper = 0, first_lower = 0;
    while ((rc = cli_lines_next(&lr, &line, e)) == 1) {
        char *p = line;
        char *t1 = cli_token(&p);
        if (!t1) {
            continue;
        }
        char *t2 = cli_token(&p), *t3 = t2 ? cli_token(&p) : NULL, *t4 = t3 ? cli_token(&p) : NULL;
        if (!t3 || t4) {
            rc = cli_fail(e, CLI_E_INPUT, "%s:%lld: expected 'row column value'", path,
                          (long long)lr.line);
            break;
        }
        int64_t ij[2];
        const char *why;
        const char *tk[2] = {t1, t2};
        for (int k = 0; k < 2 && rc == 1; k++) {
            if (cli_parse_int64(tk[k], &ij[k], &why) != 0) {
                rc = cli_fail(e, CLI_E_INPUT, "%s:%lld: %s '%s' %s", path, (long long)lr.line,
                              k ? "column" : "row", tk[k], why);
            } else if (ij[k] < 1 || ij[k] > neq) {
                rc = cli_fail(e, CLI_E_INPUT,
                              "%s:%lld: %s %lld is outside the %lld equations of the .dof file",
                              path, (long long)lr.line, k ? "column" : "row", (long long)ij[k],
                              (long long)neq);
            }
        }
        if (rc != 1) {
            break;
        }
        double v;
        if (cli_parse_double(t3, &v, &why) != 0) {
            rc = cli_fail(e, CLI_E_INPUT, "%s:%lld: value '%s' %s", path, (long long)lr.line, t3,
                          why);
            break;
        }
        if (ij[0] != ij[1]) {
            int64_t *mine = ij[0] < ij[1] ? &first_upper : &first_lower;
            int64_t other = ij[0] < ij[1] ? first_lower : first_upper;
            if (!*mine) {
                *mine = lr.line;
            }
            if (other) {
                rc = cli_fail(e, CLI_E_INPUT,
                              "%s:%lld: entries on both sides of the diagonal (line %lld): ccx "
                              "writes one triangle",
                              path, (long long)lr.line, (long long)other);
                break;
            }
        }
        if (ij[0] == ij[1]) {
            diag[ij[0] - 1] = 1;
        }
        if (v == 0.0) {
            continue;
        }
        int64_t r = dof_of_eq[ij[0] - 1], c = dof_of_eq[ij[1] - 1];
        if (cli_tripvec_push(tv, r < c ? r : c, r < c ? c : r, v, lr.line, 0, path, e)) {
            rc = e->code;
            break;
        }
    }
    for (int64_t k = 0; rc == 0 && k < neq; k++) {
        if (!diag[k] && lr.line == 0) {
            rc = cli_fail(e, CLI_E_INPUT, "%s: empty file, but the .dof file lists %lld equations",
                          path, (long long)neq);
        } else if (!diag[k]) {
            rc = cli_fail(e, CLI_E_INPUT,
                          "%s:%lld: the file ends without the diagonal entry of equation %lld "
                          "(ccx writes one for every equation): is it truncated?",
                          path, (long long)lr.line, (long long)k + 1);
        }
    }
    free(diag);
    cli_lines_close(&lr);
    return rc < 0 ? e->code : rc;
}

/* ---- the job ---------------------------------------------------------------- */

int cli_ccx_read(const cli_ccx_paths *p, cli_nodes *nodes, cli_sym *M, cli_sym *K,
                 cli_msgs *notes, cli_err *e)
{
    memset(nodes, 0, sizeof *nodes);
    memset(M, 0, sizeof *M);
    memset(K, 0, sizeof *K);
    inp_state st;
    memset(&st, 0, sizeof st);
    int64_t *inp2out = NULL, *dof_of_eq = NULL, *first_line = NULL;
    unsigned char *dirs = NULL;
    cli_lines lr = {0};
    cli_tripvec tv = {0};
    int rc = read_inp(p->inp, NULL, 0, &st, e);
    if (!rc && st.nodes.n == 0) {
        rc = cli_fail(e, CLI_E_INPUT, "%s: no *NODE data", p->inp);
    }
    if (!rc) {
        rc = cli_nodes_index(&st.nodes, p->inp, e);
    }
    if (!rc && st.transform_seq && (!st.storage_end || st.transform_seq < st.storage_end)) {
        rc = cli_fail(e, CLI_E_INPUT,
                      "%s: *TRANSFORM is not supported: it turns node dofs into local "
                      "directions, which the rigid-body map cannot know",
                      st.where_transform);
    }
    if (!rc && st.boundary_seq && (!st.storage_end || st.boundary_seq < st.storage_end)) {
        rc = cli_fail(e, CLI_E_INPUT,
                      "%s: *BOUNDARY before the end of the MATRIXSTORAGE step: ccx removes the "
                      "constrained dofs from %s and %s, but flexinv needs the free-free "
                      "matrices; delete it and name the clamped nodes with --boundary",
                      st.where_boundary, p->sti, p->mas);
    }
    if (!rc && !st.storage_end) {
        cli_msgs_add(notes,
                     "%s has no complete *FREQUENCY, SOLVER=MATRIXSTORAGE step: are %s and %s "
                     "from this deck?",
                     p->inp, p->sti, p->mas);
    }

    /* JOB.dof: equations -> (node, direction), nodes in order of first use. */
    int64_t neq = 0, cap = 0;
    if (!rc) {
        inp2out = (int64_t *)malloc((size_t)st.nodes.n * sizeof *inp2out);
        if (!inp2out) {
            rc = cli_fail(e, CLI_E_INPUT, "%s: out of memory", p->dof);
        } else {
            for (int64_t k = 0; k < st.nodes.n; k++) {
                inp2out[k] = -1;
            }
            rc = cli_lines_open(&lr, p->dof, e);
        }
    }
    if (!rc) {
        char *line;
        int r;
        while ((r = cli_lines_next(&lr, &line, e)) == 1) {
            char *q = line;
            char *tok = cli_token(&q);
            if (!tok) {
                continue;
            }
            char *dot = strchr(tok, '.');
            int64_t node = 0, dir = 0;
            const char *why;
            if (cli_token(&q) || !dot) {
                rc = cli_fail(e, CLI_E_INPUT, "%s:%lld: expected 'node.direction'", p->dof,
                              (long long)lr.line);
                break;
            }
            *dot = '\0';
            if (cli_parse_int64(tok, &node, &why) != 0 || cli_parse_int64(dot + 1, &dir, &why)) {
                rc = cli_fail(e, CLI_E_INPUT, "%s:%lld: expected 'node.direction'", p->dof,
                              (long long)lr.line);
                break;
            }
            if (dir < 1 || dir > 3) {
                rc = cli_fail(e, CLI_E_INPUT,
                              "%s:%lld: direction %lld of node %lld is not a displacement "
                              "(1, 2 or 3): only solid models with translational dofs are "
                              "supported",
                              p->dof, (long long)lr.line, (long long)dir, (long long)node);
                break;
            }
            int64_t k = cli_nodes_find(&st.nodes, tok);
            if (k < 0) {
                rc = cli_fail(e, CLI_E_INPUT,
                              "%s:%lld: node %s is not in a *NODE block of %s (nodes that ccx "
                              "generates for beam or shell elements are not supported)",
                              p->dof, (long long)lr.line, tok, p->inp);
                break;
            }
            if (neq == cap) {
                cap = cap ? 2 * cap : 1024;
                int64_t *d = (int64_t *)realloc(dof_of_eq, (size_t)cap * sizeof *d);
                if (!d) {
                    rc = cli_fail(e, CLI_E_INPUT, "%s: out of memory", p->dof);
                    break;
                }
                dof_of_eq = d;
            }
            if (inp2out[k] < 0) {
                inp2out[k] = nodes->n;
                if (cli_nodes_add(nodes, tok, st.nodes.xyz + 3 * k, st.nodes.line[k], p->inp,
                                  e)) {
                    rc = e->code;
                    break;
                }
                unsigned char *d2 = (unsigned char *)realloc(dirs, (size_t)nodes->cap);
                int64_t *f2 = (int64_t *)realloc(first_line, (size_t)nodes->cap * sizeof *f2);
                if (d2) {
                    dirs = d2;
                }
                if (f2) {
                    first_line = f2;
                }
                if (!d2 || !f2) {
                    rc = cli_fail(e, CLI_E_INPUT, "%s: out of memory", p->dof);
                    break;
                }
                dirs[nodes->n - 1] = 0;
                first_line[nodes->n - 1] = lr.line;
            }
            int64_t o = inp2out[k];
            unsigned bit = 1u << (dir - 1);
            if (dirs[o] & bit) {
                rc = cli_fail(e, CLI_E_INPUT, "%s:%lld: %lld.%lld repeats an earlier line",
                              p->dof, (long long)lr.line, (long long)node, (long long)dir);
                break;
            }
            dirs[o] |= (unsigned char)bit;
            dof_of_eq[neq++] = 3 * o + (dir - 1);
        }
        if (r < 0) {
            rc = e->code;
        }
        cli_lines_close(&lr);
    }
    if (!rc && neq == 0) {
        rc = cli_fail(e, CLI_E_INPUT, "%s: no equations", p->dof);
    }
    for (int64_t o = 0; !rc && o < nodes->n; o++) {
        if (dirs[o] != 7) {
            char have[8];
            int h = 0;
            for (int d = 0; d < 3; d++) {
                if (dirs[o] & (1u << d)) {
                    have[h++] = (char)('1' + d);
                    have[h++] = ',';
                }
            }
            have[h ? h - 1 : 0] = '\0';
            rc = cli_fail(e, CLI_E_INPUT,
                          "%s:%lld: node %s has only direction(s) %s: the others were removed "
                          "(by *BOUNDARY, *EQUATION, MPCs or contact); flexinv needs the free "
                          "model with all three",
                          p->dof, (long long)first_line[o], cli_node_id(nodes, o), have);
        }
    }
    if (!rc) {
        rc = cli_nodes_index(nodes, p->inp, e);
    }
    if (!rc && nodes->n < st.nodes.n) {
        cli_msgs_add(notes,
                     "%lld of the %lld nodes of %s have no equations in %s (not attached to "
                     "any element) and are left out",
                     (long long)(st.nodes.n - nodes->n), (long long)st.nodes.n, p->inp, p->dof);
    }
    if (!rc) {
        struct stat si, sm;
        if (stat(p->inp, &si) == 0 && stat(p->sti, &sm) == 0 && sm.st_mtime < si.st_mtime) {
            cli_msgs_add(notes, "%s is older than %s: rerun ccx if the deck changed", p->sti,
                         p->inp);
        }
    }
    const int64_t n = 3 * nodes->n;
    if (!rc) {
        rc = read_triplets(p->mas, neq, dof_of_eq, &tv, e);
    }
    if (!rc) {
        rc = cli_assemble(&tv, n, 0, 0.0, p->mas, M, e);
    }
    if (!rc) {
        rc = read_triplets(p->sti, neq, dof_of_eq, &tv, e);
    }
    if (!rc) {
        rc = cli_assemble(&tv, n, 0, 0.0, p->sti, K, e);
    }
    cli_tripvec_free(&tv);
    free(inp2out);
    free(dof_of_eq);
    free(dirs);
    free(first_line);
    cli_nodes_free(&st.nodes);
    if (rc) {
        cli_nodes_free(nodes);
        cli_sym_free(M);
        cli_sym_free(K);
    }
    return rc;
}
