"""Firmware application rules: integers only, file headers, commented includes.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
APP = sorted((ROOT / "firmware" / "app").rglob("*.[ch]"))
HAL = sorted((ROOT / "firmware" / "hal").glob("*.h"))
PORT = sorted((ROOT / "firmware" / "ports" / "native").glob("*.[ch]"))
FUZZ = sorted((ROOT / "tests" / "fuzz").glob("*.[ch]"))


def code_only(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.DOTALL)
    text = re.sub(r"//[^\n]*", "", text)
    return re.sub(r'"(\\.|[^"\\])*"', '""', text)


def test_application_uses_integers_only():
    for path in APP + HAL:
        code = code_only(path.read_text())
        assert not re.search(r"\b(float|double)\b", code), path
        assert not re.search(r"\d\.\d*[fF]?\b|\b\d+[eE][+-]?\d+\b", code), path


def test_three_line_headers():
    for path in APP + HAL + PORT + FUZZ:
        lines = path.read_text().splitlines()
        start = 1 if lines[0].startswith("// GENERATED") else 0
        assert lines[start].startswith("// "), path
        assert lines[start + 1] == "// Copyright (C) 2026 smactl authors", path
        assert lines[start + 2] == "// SPDX-License-Identifier: MIT", path


def test_every_include_says_what_it_is_for():
    for path in APP + HAL + PORT + FUZZ:
        for line in path.read_text().splitlines():
            if line.startswith("#include"):
                assert "//" in line, f"{path}: {line}"


def test_hardware_only_through_the_hal():
    for path in APP:
        code = path.read_text()
        assert "ports/" not in code and "sim/" not in code, path
        for inc in re.findall(r'#include [<"]([^>"]+)', code):
            portable = (inc in {"stdint.h", "stddef.h", "string.h"}
                        or inc.startswith(("hal/", "generated/"))
                        or (path.parent / inc).exists() or (ROOT / "firmware" / "app" / inc).exists()
                        or (ROOT / "firmware" / "core" / inc).exists())
            assert portable, f"{path}: {inc}"
