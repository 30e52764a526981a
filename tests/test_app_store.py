"""Parameter storage: a save torn at every byte offset keeps the last good set (ASan + UBSan).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pathlib
import subprocess

EXE = pathlib.Path(__file__).resolve().parents[1] / "build" / "native" / "test_store"


def test_torn_writes_keep_the_last_good_set():
    r = subprocess.run([str(EXE)], capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "failures 0" in r.stdout
