/* SPDX-License-Identifier: MIT */
/*
 * The distributed evaluation of the command-line tool:
 *
 *   mpirun -np P flexinv eval --mass M.mtx ... --backend slepc
 *
 * Input: rank 0 reads every file, exactly as a one-process run does, and
 * the library's flexinv_create_mpi broadcasts the model (matrices, nodes,
 * boundary, settings) to the other ranks, which never open a file. Each
 * rank then holds the whole model (its context), and flexinv_compute_mpi
 * distributes the eigenproblem's rows. Output: rank 0 writes the JSON and
 * MBDyn files from its result; the other ranks write nothing.
 *
 * Protocol, so that no rank waits forever: the other ranks first wait for
 * one integer from rank 0, 0 to go on (rank 0 has read its input and
 * calls create), or rank 0's exit status when it failed earlier (bad
 * command line, unreadable file), with which they exit too. After that,
 * create and compute are collective and return the same status on every
 * rank. --backend slepc-iterative selects the conjugate-gradient inner
 * solver instead of MUMPS.
 */
#include "mpi_eval.h"

#include <string.h>

int cli_mpi_requested(int argc, char **argv)
{
    for (int i = 2; i < argc; i++) {
        const char *v = NULL;
        if (strcmp(argv[i], "--backend") == 0 && i + 1 < argc) {
            v = argv[i + 1];
        } else if (strncmp(argv[i], "--backend=", 10) == 0) {
            v = argv[i] + 10;
        }
        if (v && (strcmp(v, "slepc") == 0 || strcmp(v, "slepc-iterative") == 0)) {
            return 1;
        }
    }
    return 0;
}

static int inner_of(const char *name)
{
    if (strcmp(name, "slepc") == 0) {
        return FLEXINV_MPI_INNER_DIRECT;
    }
    if (strcmp(name, "slepc-iterative") == 0) {
        return FLEXINV_MPI_INNER_ITERATIVE;
    }
    return -1;
}

int cli_mpi_backend(cli_mpi *mp, const char *name)
{
    int inner = inner_of(name);
    if (inner < 0) {
        return -1;
    }
    mp->ms.inner = inner;
    return 0;
}

/* A rank other than 0: wait for rank 0, then create and compute. */
static int follower(cli_mpi *mp)
{
    int go = 0;
    MPI_Bcast(&go, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (go != 0) {
        return go;
    }
    flexinv_ctx *ctx = NULL;
    flexinv_info info;
    if (flexinv_create_mpi(&ctx, NULL, NULL, 0, MPI_COMM_WORLD, &info) != FLEXINV_OK) {
        return CLI_E_NUMERIC;
    }
    flexinv_mpi_settings ms;
    MPI_Bcast(&ms, (int)sizeof ms, MPI_BYTE, 0, MPI_COMM_WORLD);
    flexinv_status st = flexinv_compute_mpi(ctx, MPI_COMM_WORLD, &ms, &info);
    flexinv_destroy(ctx);
    (void)mp;
    return st == FLEXINV_OK ? 0 : CLI_E_NUMERIC;
}

int cli_mpi_begin(cli_mpi *mp, int *argc, char ***argv)
{
    memset(mp, 0, sizeof *mp);
    flexinv_mpi_settings_default(&mp->ms);
    MPI_Init(argc, argv);
    MPI_Comm_rank(MPI_COMM_WORLD, &mp->rank);
    MPI_Comm_size(MPI_COMM_WORLD, &mp->size);
    mp->active = 1;
    if (mp->rank == 0) {
        return -1;
    }
    int rc = follower(mp);
    MPI_Finalize();
    return rc;
}

flexinv_status cli_mpi_create(cli_mpi *mp, flexinv_ctx **ctx, const flexinv_model *mdl,
                              const flexinv_settings *s, flexinv_info *info)
{
    int go = 0;
    MPI_Bcast(&go, 1, MPI_INT, 0, MPI_COMM_WORLD);
    mp->released = 1;
    return flexinv_create_mpi(ctx, mdl, s, 0, MPI_COMM_WORLD, info);
}

flexinv_status cli_mpi_compute(cli_mpi *mp, flexinv_ctx *ctx, flexinv_info *info)
{
    MPI_Bcast(&mp->ms, (int)sizeof mp->ms, MPI_BYTE, 0, MPI_COMM_WORLD);
    return flexinv_compute_mpi(ctx, MPI_COMM_WORLD, &mp->ms, info);
}

int cli_mpi_end(cli_mpi *mp, int rc)
{
    if (!mp->active) {
        return rc;
    }
    if (!mp->released) {
        int stop = rc ? rc : CLI_E_USAGE;
        MPI_Bcast(&stop, 1, MPI_INT, 0, MPI_COMM_WORLD);
        mp->released = 1;
    }
    MPI_Finalize();
    return rc;
}
