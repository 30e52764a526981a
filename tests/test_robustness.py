"""`smactl experiment robustness`: the results.json shape, the table and figure, bad input.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import json
import sys

import pytest
from smactl import cli


@pytest.mark.slow
def test_one_variant_end_to_end(tmp_path, capsys, monkeypatch):
    """Catches a local pool that imports Dask (the import fails here: exit 11) and a
    results.json that does not say where it ran."""
    monkeypatch.setitem(sys.modules, "distributed", None)
    rc = cli.main(["experiment", "robustness", "--out", str(tmp_path), "--jobs", "2",
                   "--pid-iterations", "1", "--tde-iterations", "1",
                   "--variants", "friction_none"])
    assert rc == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["executor"] == {"scheduler": None, "workers": 2, "threads": 2}
    entry = results["variants"]["friction_none"]
    for law in ("tdesmc", "pid"):
        for speed in ("low", "mid", "high"):
            stats = entry[law][speed]
            assert 0.0 < stats["rms_deg"] <= stats["max_deg"] < 20.0
        assert entry[law]["load"]["rms_deg"] > 0.0
        assert 0.0 <= entry["hold_pp_deg"][law] < 20.0
        assert entry["hold_pp_deg"][law] == max(entry["hold_pp_by_angle_deg"][law].values())
    assert entry["reason"].startswith("no friction")
    assert entry["gains"]["tdesmc"]["hold_band"] >= 0.04
    assert (tmp_path / "robustness.png").stat().st_size > 10_000
    table = (tmp_path / "table.md").read_text()
    assert "| friction_none |" in table and table in capsys.readouterr().out


def test_unknown_variant_is_one_line_error_exit_1(tmp_path, capsys):
    """Mutation caught: the output directory created before the variants are checked."""
    out = tmp_path / "rob"
    rc = cli.main(["experiment", "robustness", "--out", str(out), "--variants", "nope"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "unknown variant(s): nope" in err and "\n" not in err
    assert not out.exists()
