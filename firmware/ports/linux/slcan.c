// Native CAN: the slcan (Lawicel) ASCII protocol on a pty, as python-can's slcan bus speaks it
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#define _DEFAULT_SOURCE
#include <stdio.h>     // snprintf
#include <string.h>    // strlen, memcpy, memmove
#include <unistd.h>    // read, write
#include "hal/can.h"   // declarations
#include "linux.h"  // linux_can_*

enum { RX_QUEUE = 64, LINE_MAX = 32, TX_SIZE = 4096 };
static int fd = -1;
static int bus_open;
static struct can_frame queue[RX_QUEUE];
static unsigned q_head, q_count;
static char line[LINE_MAX];
static unsigned line_len;
// Lines wait here until the pty takes them: a full pty takes part of a write, and a frame
// cut in two would reach the host as wrong frames. A line with no room is dropped whole, as
// a bus loses a frame.
static char tx[TX_SIZE];
static size_t tx_len;

int linux_can_open_pty(void)
{
    fd = linux_pty_open("CAN slcan pty");
    return fd < 0 ? -1 : 0;
}

static void flush(void)
{
    ssize_t n = tx_len != 0 ? write(fd, tx, tx_len) : 0;
    if (n <= 0)
        return;
    memmove(tx, tx + n, tx_len - (size_t)n);
    tx_len -= (size_t)n;
}

static int put_line(const char *s, size_t n)
{
    if (TX_SIZE - tx_len < n)
        return -1;
    memcpy(tx + tx_len, s, n);
    tx_len += n;
    flush();
    return 0;
}

static int hex_value(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

// "tIIILDD..": a standard data frame; anything malformed is ignored (answered with BEL).
static int parse_frame(struct can_frame *f)
{
    if (line_len < 5)
        return -1;
    int id = 0;
    for (unsigned i = 1; i < 4; i++) {
        int h = hex_value(line[i]);
        if (h < 0)
            return -1;
        id = id << 4 | h;
    }
    int dlc = hex_value(line[4]);
    if (id > 0x7FF || dlc < 0 || dlc > 8 || line_len != 5u + 2u * (unsigned)dlc)
        return -1;
    f->id = (uint16_t)id;
    f->dlc = (uint8_t)dlc;
    for (int i = 0; i < dlc; i++) {
        int hi = hex_value(line[5 + 2 * i]), lo = hex_value(line[6 + 2 * i]);
        if (hi < 0 || lo < 0)
            return -1;
        f->data[i] = (uint8_t)(hi << 4 | lo);
    }
    return 0;
}

static void handle_line(void)
{
    struct can_frame f;
    const char *answer = "\r";
    switch (line[0]) {
    case 'O':
    case 'L':
        bus_open = 1;
        break;
    case 'C':
        bus_open = 0;
        break;
    case 't':
        if (parse_frame(&f) != 0) {
            answer = "\a";
        } else if (bus_open && q_count < RX_QUEUE) {
            queue[(q_head + q_count++) % RX_QUEUE] = f;
            answer = "z\r";
        }
        break;
    default: // S (bitrate), s, V, N...: accepted, nothing to configure on a virtual bus
        break;
    }
    put_line(answer, strlen(answer));
}

void linux_can_poll(void)
{
    char buf[256];
    ssize_t n;
    if (fd < 0)
        return;
    flush();
    while ((n = read(fd, buf, sizeof buf)) > 0) {
        for (ssize_t i = 0; i < n; i++) {
            if (buf[i] == '\r') {
                line[line_len < LINE_MAX ? line_len : LINE_MAX - 1] = 0;
                if (line_len < LINE_MAX && line_len > 0)
                    handle_line();
                line_len = 0;
            } else if (line_len < LINE_MAX) {
                line[line_len++] = buf[i];
            }
        }
    }
}

int hal_can_recv(struct can_frame *f)
{
    if (q_count == 0)
        return 0;
    *f = queue[q_head];
    q_head = (q_head + 1) % RX_QUEUE;
    q_count--;
    return 1;
}

int hal_can_send(const struct can_frame *f)
{
    char out[LINE_MAX];
    if (fd < 0 || !bus_open)
        return -1;
    int n = snprintf(out, sizeof out, "t%03X%u", f->id & 0x7FFu, f->dlc);
    for (unsigned i = 0; i < f->dlc && i < 8; i++)
        n += snprintf(out + n, sizeof out - (size_t)n, "%02X", f->data[i]);
    out[n++] = '\r';
    return put_line(out, (size_t)n);
}
