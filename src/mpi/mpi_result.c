/* SPDX-License-Identifier: MIT */
/*
 * The result of a distributed compute, stored as flexinv_compute stores
 * its own: one block owned by the context, the arrays laid out in the
 * same order, so that flexinv_get_result and flexinv_destroy need not
 * know where a result came from.
 * The layout and the model outputs are api.c's (flexinv_i_layout_result,
 * flexinv_i_model_outputs).
 */
#include "mpi_internal.h"

#include <string.h>

void flexinv_i_mpi_install(flexinv_ctx *ctx, flexinv_result *res, double *block, flexinv_int m,
                           int hstruct)
{
    flexinv_i_model_outputs(ctx, res, m, hstruct);
    flexinv_i_free(&ctx->mem, ctx->res_block);
    ctx->res_block = block;
    ctx->res = *res;
    ctx->have_result = 1;
}
