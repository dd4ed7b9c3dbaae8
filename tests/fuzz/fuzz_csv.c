/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the node file reader (tools/cli/io_csv.c): the
 * bytes are the CSV file. A table read must hold at least one node, each
 * found under its own id by the hash index, with an id free of blanks and
 * finite coordinates; then, as tools/cli/main.c does for --boundary and
 * --normalize, a few ids taken from the table and from the input are
 * looked up. Any error is fine if it is an input error whose message
 * names the file; crashes, sanitizer reports, leaks and an inconsistent
 * table are not.
 */
#define _GNU_SOURCE
#include "fuzz_files.h"

#include <stdint.h>

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    static const char *const names[] = {"nodes.csv"};
    fuzz_files_init("fuzz_csv", names, 1);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_scratch.path[0];
    fuzz_files_set(0, data, size);
    cli_err e = {0, ""};
    cli_nodes nd;
    int rc = cli_csv_read_nodes(path, &nd, &e);
    if (rc) {
        fuzz_check_error(rc, &e, path);
        if (nd.n != 0 || nd.ids || nd.xyz || nd.hash) {
            abort(); /* a failed read frees what it built */
        }
        return 0;
    }
    if (nd.n < 1) {
        abort();
    }
    fuzz_check_nodes(&nd);
    if (fuzz_verbose) {
        fprintf(stderr, "nodes: %lld\n", (long long)nd.n);
    }
    /* Lookups of names that may or may not be ids (the last bytes of the
     * input, an id with a character appended): a hit is that very id. */
    char probe[2][64];
    size_t k = size < 8 ? size : 8;
    memcpy(probe[0], data + size - k, k);
    probe[0][k] = '\0';
    snprintf(probe[1], sizeof probe[1], "%.60sx", cli_node_id(&nd, nd.n - 1));
    for (int p = 0; p < 2; p++) {
        int64_t f = cli_nodes_find(&nd, probe[p]);
        if (f >= 0 && strcmp(cli_node_id(&nd, f), probe[p]) != 0) {
            abort();
        }
    }
    cli_nodes_free(&nd);
    return 0;
}
