// State transitions requested by the host (serial commands and CAN set_state)
// Copyright (C) 2026 smactl authors
// SPDX-License-Identifier: MIT
#ifndef SMACTL_STATE_H
#define SMACTL_STATE_H

#include "generated/proto.h" // enum error_code

// The CAN set_state action codes; the serial commands map onto the same requests.
enum state_action {
    ACTION_DISARM, ACTION_ARM, ACTION_RUN, ACTION_STOP, ACTION_CLEAR_FAULTS,
};

enum error_code state_request(enum state_action action);

#endif // state.h
