"""Parameter storage: a save torn at every byte offset keeps the last good set (ASan + UBSan).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pathlib
import subprocess

import pytest

BUILD = pathlib.Path(__file__).resolve().parents[1] / "build" / "native"


# native: 512-byte slots in a file; stm32f4: the board's two 128 KiB flash sectors.
@pytest.mark.parametrize("exe, slot_size", [("test_store", 512),
                                            ("test_store_stm32f4", 128 * 1024)])
def test_torn_writes_keep_the_last_good_set(exe, slot_size):
    """Torn saves at every offset, also with generations at the 2^32 wrap (0xFFFFFFFE,
    0xFFFFFFFF, 0, 1, in either slot; tests/app/test_store.c sets them through a test hook),
    and erasing one slot leaves the other byte for byte.

    Mutations tried: store.c's `(int32_t)((uint32_t)g1 - (uint32_t)g0) > 0` replaced by
    `g1 > g0` gives 1252 failures (newest slot, next generation, torn save at the wrap);
    dropping the slot offset in linux/nvm.c's hal_nvm_erase fails the slot check.
    """
    r = subprocess.run([str(BUILD / exe)], capture_output=True, text=True, timeout=60,
                       check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"slot size {slot_size}," in r.stdout
    assert "failures 0" in r.stdout


def test_every_command_keeps_the_ownership_rules_and_tx_is_locked():
    """tests/app/test_contexts.c: every serial command and CAN frame, in each state, with
    ticks between them, against the ownership rules of firmware/app/owner.h (the poll
    writes tick-owned state only with the tick masked, the tick never writes poll-owned
    state); a gain written while running reaches the law at the next tick's start; every
    transmit-buffer write is under the lock. Mutations tried, each fails it: state_request
    without its lock (arm, run: 11 violations), control_stage building into the active law
    (7), config_write without its lock (a mode switch while running, 5), the loop_jitter
    reset or the stream append without the lock (1 and 2), the tick feeding the link
    watchdog (171: the tick wrote poll-owned state), dropping the lock in link_send, the
    feed-forward player writing its profile's header from the tick. The profile's chunks
    are refused while it plays and accepted with ffwd off while running."""
    r = subprocess.run([str(BUILD / "test_contexts")], capture_output=True, text=True,
                       timeout=60, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "contexts: failures 0" in r.stdout
