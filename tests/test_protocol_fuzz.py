"""Fuzz the frame parser and command dispatcher under ASan + UBSan for a bounded time.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

build/native/fuzz_frames is a standalone driver (gcc, -fsanitize=address,undefined): it
replays tests/fuzz/corpus and then mutates it. It aborts when a rejected frame is not
counted or changes device state, or a refused command changes anything but the watchdog
feed. The same file builds as a libFuzzer target with clang (-DSMACTL_LIBFUZZER
-fsanitize=fuzzer,address,undefined), which CI installs; it runs from a copy of the corpus.
"""

import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FUZZ = ROOT / "build" / "native" / "fuzz_frames"
LIBFUZZER = ROOT / "build" / "native" / "fuzz_frames_libfuzzer"
CORPUS = ROOT / "tests" / "fuzz" / "corpus"
SECONDS = 6


def test_corpus_is_checked_in():
    names = {p.stem for p in CORPUS.glob("*.bin")}
    assert {"session_run", "crc_broken", "truncated", "oversize", "dup"} <= names


def test_fuzz_frames_bounded_run():
    r = subprocess.run([str(FUZZ), str(CORPUS), str(SECONDS), "12345"], capture_output=True,
                       text=True, timeout=SECONDS + 30, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    words = r.stdout.split()
    stats = dict(zip(words[::2], map(int, words[1::2]), strict=True))
    print(r.stdout)
    assert stats["corpus"] >= 15
    assert stats["executions"] > 100000
    assert stats["rejected"] > 10000 and stats["refused"] > 1000 and stats["rx_ok"] > 0


@pytest.mark.skipif(not LIBFUZZER.exists(),
                    reason="clang with libclang-rt-14-dev not installed (apt-get install "
                           "--no-install-recommends clang libclang-rt-14-dev), so make built "
                           "no libFuzzer target")
def test_libfuzzer_bounded_run(tmp_path):
    corpus = tmp_path / "corpus"
    shutil.copytree(CORPUS, corpus)
    r = subprocess.run([str(LIBFUZZER), f"-max_total_time={SECONDS}", "-seed=1",
                        "-print_final_stats=1", str(corpus)],
                       capture_output=True, text=True, timeout=SECONDS + 60, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    runs = int(r.stderr.split("stat::number_of_executed_units:")[1].split()[0])
    assert runs > 10000
    assert len(list(corpus.iterdir())) > len(list(CORPUS.iterdir()))  # coverage grew it
