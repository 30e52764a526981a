// Target side of the golden-vector harness: writes through semihosting to a host file
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#include "golden.h"   // golden_run, golden_write
#include "semihost.h" // semihost_open_write, semihost_write, semihost_close

// Relative to QEMU's working directory, which the test chooses.
static const char GOLDEN_TARGET_PATH[] = "golden-arm.bin";

static int golden_handle;

int golden_write(const void *data, size_t len)
{
    return semihost_write(golden_handle, data, len);
}

// startup.c passes the return value to SYS_EXIT_EXTENDED, so it becomes QEMU's status.
int main(void)
{
    golden_handle = semihost_open_write(GOLDEN_TARGET_PATH);
    if (golden_handle < 0)
        return GOLDEN_OPEN_FAILED;
    enum golden_status status = golden_run();
    semihost_close(golden_handle);
    return (int)status;
}
