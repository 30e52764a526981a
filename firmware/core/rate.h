// The control rate: the paper's sampling period L = 1 ms
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_RATE_H
#define SMACTL_RATE_H

enum { CTRL_RATE_HZ = 1000 };

#endif // rate.h
