"""The C frame encoder (its CRC unrolled by 16 bytes, then by words, then by bytes) against
the host's at every length across the unrolled loops' boundaries.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pathlib
import random
import subprocess

from smactl.wire import codec as p

VECTORS = pathlib.Path(__file__).resolve().parents[1] / "build" / "native" / "vectors"


def test_every_frame_length_through_the_unrolled_crc_matches_the_host():
    """Frames of 2 to 71 CRC'd bytes (seq, msg, payload), so that every remainder mod 16
    is met with and without a 16-byte pass, in random and in all-zero bytes. Mutations
    caught: the word loop's bound `n & 12u` as `n & 8u` (a word left out), the 16-byte
    pass's bound as `n & ~31u`, a word of the 16-byte pass read at the wrong offset."""
    rng = random.Random(16)
    cases = [(rng.randrange(256), rng.randrange(256), rng.randbytes(k)) for k in range(70)]
    cases += [(0, 0, bytes(k)) for k in range(0, 70, 7)]
    lines = "".join(f"enc {s} {m} {pl.hex()}\n" for s, m, pl in cases)
    out = subprocess.run([str(VECTORS)], input=lines, capture_output=True, text=True,
                         check=True, timeout=10).stdout.split()
    assert [bytes.fromhex(h) for h in out] == [p.encode_frame(s, m, pl) for s, m, pl in cases]
