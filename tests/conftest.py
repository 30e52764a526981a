"""Shared pytest fixtures: repository paths and C test-binary builds.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
CORE = ROOT / "firmware" / "core"
BUILD = ROOT / "build" / "tests"

C_FLAGS = ["-std=c11", "-Wall", "-Wextra", "-Wconversion", "-Werror", "-g"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]


def build_c_test(name: str, sources: list[pathlib.Path], extra: list[str]) -> pathlib.Path:
    """Compile a C test binary against the core; returns its path."""
    BUILD.mkdir(parents=True, exist_ok=True)
    exe = BUILD / name
    cmd = ["gcc", *C_FLAGS, *extra, f"-I{CORE}", *map(str, sources), "-o", str(exe), "-lm"]
    subprocess.run(cmd, check=True)
    return exe


@pytest.fixture(scope="session")
def core_sources() -> list[pathlib.Path]:
    return sorted(CORE.glob("*.c"))
