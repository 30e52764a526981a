// Parameter sets in non-volatile storage: two slots, format version, generation, CRC-32
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_STORE_H
#define SMACTL_STORE_H

#include "generated/proto.h" // enum error_code

// Write the current parameters to the slot not holding the newest valid set.
enum error_code store_save(void);

// Apply the newest valid stored set over the current values. Stored values that fail
// today's validation (unknown id, out of range) are skipped and keep their value.
enum error_code store_load(void);

#endif // store.h
