// Host side of the golden-vector harness: writes the outputs to the file in argv[1]
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include <stdio.h>  // fopen, fwrite, fclose
#include "golden.h" // golden_run, golden_write

static FILE *golden_file;

int golden_write(const void *data, size_t len)
{
    return fwrite(data, 1, len, golden_file) == len ? 0 : -1;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s OUTPUT\n", argv[0]);
        return GOLDEN_OPEN_FAILED;
    }
    golden_file = fopen(argv[1], "wb");
    if (!golden_file)
        return GOLDEN_OPEN_FAILED;
    enum golden_status status = golden_run();
    if (fclose(golden_file) != 0 && status == GOLDEN_OK)
        status = GOLDEN_WRITE_FAILED;
    return (int)status;
}
