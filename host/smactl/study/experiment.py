"""`smactl experiment paper`: the paper's experimental section rerun on the simulated rig.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Tunes PID by PSO and m-bar by the paper's rule, runs PID and TDE-HTSMC on the three
trajectories and the added-load case, prints Tables 2-4 beside the paper's and writes
results.json and the figures. Errors are against the true simulated angle; the
measured-angle errors are reported next to them.

Two feed-forward rows (smactl.study.ffwd, docs/feedforward.md): the feed-forward law with
the profile learned on the plant model alone (noise seeds of its own, no load: in the load
case it does not know the load), and ILC on the simulated rig itself after ILC_RUNS runs on
seeds 1.. from no profile (the load case: the load added from run LOAD_AFTER_RUN + 1 on).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import platform
import subprocess
import sys
import time

import numpy as np

from smactl.sim import closed_loop
from smactl.sim.plant import PARAMS_FILE, RigParams
from smactl.study import executor, ffwd, tune
from smactl.wire.codec import PAPER_PRESETS

SPEEDS = tuple(PAPER_PRESETS)
PAPER = {
    "rms": {"pid": (0.4661, 0.8168, 1.3712), "tdesmc": (0.0573, 0.0677, 0.1299)},
    "max": {"pid": (0.7597, 1.1052, 2.1980), "tdesmc": (0.2356, 0.3468, 0.6475)},
    "load": {"no_load": 0.0680, "added_load": 0.0877, "delta_u_A": 0.0364},
}
# Table rows: label, law key in results.json, the paper's row to compare with.
ILC_RUNS, LOAD_AFTER_RUN = 10, 5
TABLE_ROWS = (("PID (our PSO)", "pid", "pid"), ("PID (paper gains)", "pid_paper_gains", "pid"),
              ("TDE-HTSMC (paper)", "tdesmc", "tdesmc"),
              ("TDE-HTSMC (default)", "tdesmc_default", "tdesmc"),
              ("TDE-HTSMC (feed-forward)", "tdesmc_ffwd", "tdesmc"),
              (f"ILC after {ILC_RUNS} runs", "tdesmc_ilc", "tdesmc"))


def _run(spec: tuple) -> dict:
    """One closed loop in a worker: (law, gains, trajectory, seed, load[, profile])."""
    law, gains, trajectory, seed, load, *profile = spec
    r = closed_loop.run(law, gains, trajectory, seed=seed,
                        load_change_tick=0 if load else None, ffwd=(profile or [None])[0])
    return _kept(r)


def _kept(r: dict) -> dict:
    keep = ("t", "theta_ref", "theta_true", "u", "error")
    out = {k: r[k] for k in keep}
    out.update({k: float(r[k]) for k in ("rms", "max", "rms_meas", "max_meas")})
    out["noise_A"] = tune.input_noise(r["u"])
    return out


def _model_profile(speed: str):
    """The feed-forward law's profile for speed from the shipped model alone (a worker)."""
    rig = ffwd.ModelRig(speed, RigParams.from_file(), "tdesmc", ffwd.FFWD_TDESMC)
    return ffwd.model_profile(rig)


def _ilc(spec: tuple) -> dict:
    """ILC on the simulated rig (a worker): (speed, seed, load): ILC_RUNS runs from no
    profile on seeds seed.., the load from LOAD_AFTER_RUN on; the last run and the
    RMS per run."""
    speed, seed, load = spec
    rig = ffwd.ModelRig(speed, RigParams.from_file(), "tdesmc", ffwd.FFWD_TDESMC)
    last = {}
    learner, _stats = ffwd.learn_on_model(
        rig, ffwd.default_design("tdesmc", ffwd.FFWD_TDESMC, rig.i_max()), ILC_RUNS, seed,
        load_after_run=LOAD_AFTER_RUN if load else None, patience=None,
        progress=lambda j, r: last.update(r))
    return {**_kept(last), "rms_per_run": learner.history}


def _provenance(seed: int, gains: dict) -> dict:
    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], capture_output=True, text=True,
                                  cwd=pathlib.Path(__file__).parent, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return "unknown"

    return {
        "git_revision": git("rev-parse", "HEAD"),
        "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "config_file": str(PARAMS_FILE.name),
        "config_sha256": hashlib.sha256(PARAMS_FILE.read_bytes()).hexdigest(),
        "seed": seed,
        "gains": gains,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "noise_criterion": {"input_above_hz": tune.NOISE_CUTOFF_HZ,
                            "threshold_A": tune.NOISE_THRESHOLD_A},
    }


def _table(title: str, rows: list[tuple[str, list[float], list[float]]], cols) -> str:
    head = f"{title}\n{'':24}" + "".join(f"{c:>20}" for c in cols)
    lines = [head, f"{'':24}" + "".join(f"{'ours':>10}{'paper':>10}" for _ in cols)]
    for name, ours, paper in rows:
        cells = "".join(f"{o:>10.4f}{p:>10.4f}" for o, p in zip(ours, paper, strict=True))
        lines.append(f"{name:24}{cells}")
    return "\n".join(lines)


def run_paper(args: argparse.Namespace) -> int:
    out = pathlib.Path(args.out or "out/paper")
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    from tqdm import tqdm

    with executor.pool(args.jobs, args.scheduler) as pool:
        bar = tqdm(total=args.pso_iterations, desc="PSO (PID, MSE)", unit="it", file=sys.stderr,
                   mininterval=1.0)

        def progress(it: int, best: float) -> None:
            bar.set_postfix(mse=f"{best:.4g}")
            bar.update(1)

        pid_gains, pso_result = tune.tune_pid(pool.map, args.seed, args.pso_iterations,
                                              progress=progress)
        bar.close()
        print("tuning m-bar by the paper's rule ...", file=sys.stderr)
        sweep = tune.tune_mbar(pool.map, {}, args.seed)
        tdesmc_gains = {**closed_loop.PAPER_TDESMC, "mbar": sweep.chosen}
        plain = closed_loop.PLAIN_PAPER_TDESMC

        specs = {}
        for speed in SPEEDS:
            specs[("pid", speed)] = ("pid", pid_gains, speed, args.seed, False)
            specs[("pid_paper_gains", speed)] = ("pid", closed_loop.PAPER_PID, speed, args.seed,
                                                 False)
            specs[("tdesmc", speed)] = ("tdesmc", tdesmc_gains, speed, args.seed, False)
            specs[("lsmc", speed)] = ("lsmc", tdesmc_gains, speed, args.seed, False)
            specs[("tdesmc_default", speed)] = ("tdesmc", closed_loop.DEFAULT_TDESMC, speed,
                                                args.seed, False)
        specs[("tdesmc_load", "mid")] = ("tdesmc", tdesmc_gains, "mid", args.seed, True)
        specs[("tdesmc_default_load", "mid")] = ("tdesmc", closed_loop.DEFAULT_TDESMC, "mid",
                                                 args.seed, True)
        specs[("tdesmc_plain", "mid")] = ("tdesmc", plain, "mid", args.seed, False)
        print("feed-forward profiles on the model, ILC on the rig ...", file=sys.stderr)
        learned = dict(zip(SPEEDS, pool.map(_model_profile, SPEEDS), strict=True))
        for speed in SPEEDS:
            specs[("tdesmc_ffwd", speed)] = ("tdesmc", ffwd.FFWD_TDESMC, speed, args.seed,
                                             False, learned[speed][0])
        specs[("tdesmc_ffwd_load", "mid")] = ("tdesmc", ffwd.FFWD_TDESMC, "mid", args.seed,
                                              True, learned["mid"][0])
        ilc_specs = {("tdesmc_ilc", s): (s, args.seed, False) for s in SPEEDS}
        ilc_specs[("tdesmc_ilc_load", "mid")] = ("mid", args.seed, True)
        print(f"running {len(specs)} closed loops ...", file=sys.stderr)
        runs = dict(zip(specs, pool.map(_run, specs.values()), strict=True))
        runs.update(zip(ilc_specs, pool.map(_ilc, ilc_specs.values()), strict=True))
        where = pool.where

    results = _results(runs, pid_gains, tdesmc_gains, plain, sweep, pso_result, args.seed)
    results["feedforward"] = _feedforward_results(runs, learned)
    results["elapsed_s"] = round(time.monotonic() - started, 1)
    results["executor"] = where
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    print(_report(results))
    from smactl.study import figures

    figures.write_all(out, runs, sweep)
    print(f"\nwrote {out / 'results.json'} and figures in {out}/ "
          f"({results['elapsed_s']} s)")
    return 0


def _results(runs, pid_gains, tdesmc_gains, plain, sweep, pso_result, seed) -> dict:
    def stats(key):
        r = runs[key]
        return {"rms_deg": r["rms"], "max_deg": r["max"], "rms_meas_deg": r["rms_meas"],
                "max_meas_deg": r["max_meas"], "input_noise_A": r["noise_A"]}

    def load_case(law):
        no_load, load = runs[(law, "mid")], runs[(f"{law}_load", "mid")]
        return {"no_load": {"rms_deg": no_load["rms"]},
                "added_load": {"rms_deg": load["rms"],
                               "delta_u_A": float(np.mean(load["u"]) - np.mean(no_load["u"]))}}

    laws = ("pid", "tdesmc", "pid_paper_gains", "tdesmc_default", "lsmc", "tdesmc_ffwd",
            "tdesmc_ilc")
    return {
        "trajectories": {s: {law: stats((law, s)) for law in laws} for s in SPEEDS},
        "load": load_case("tdesmc"), "load_default": load_case("tdesmc_default"),
        "load_ffwd": load_case("tdesmc_ffwd"), "load_ilc": load_case("tdesmc_ilc"),
        "tdesmc_default_params": closed_loop.DEFAULT_TDESMC,
        "plain_paper_form": {"gains": plain, **stats(("tdesmc_plain", "mid"))},
        "pid_gains": {k: pid_gains[k] for k in ("kp", "ki", "kd")},
        "pid_gains_units": "A/deg, A/(deg s), A s/deg (firmware units)",
        "pso": {"iterations": len(pso_result.history), "best_mse_deg2": pso_result.best_cost},
        "tdesmc_params": tdesmc_gains,
        "lsmc_params": tdesmc_gains,  # the lsmc rows run the TDE-HTSMC's gains and chain
        "mbar_sweep": {"mbar": sweep.mbar, "input_noise_A": sweep.noise_a,
                       "rms_deg": sweep.rms_deg, "chosen": sweep.chosen},
        "paper": PAPER,
        "errors_against": "true simulated angle (rms_meas/max_meas: against the measured angle)",
        "provenance": _provenance(seed, {"pid": pid_gains, "tdesmc": tdesmc_gains}),
    }


def _feedforward_results(runs: dict, learned: dict) -> dict:
    """How the two feed-forward rows were made: the law, the model's ILC, the ILC per run."""
    return {"law": ffwd.FFWD_TDESMC,
            "model": {s: {"design": report["design"].describe(), "runs": report["runs"],
                          "best_run": report["best_run"] + 1,
                          "rms_per_run": report["rms_per_run"]}
                      for s, (_profile, report) in learned.items()},
            "ilc_rms_per_run": {**{s: runs[("tdesmc_ilc", s)]["rms_per_run"] for s in SPEEDS},
                                "mid_load": runs[("tdesmc_ilc_load", "mid")]["rms_per_run"]},
            "ilc_load_after_run": LOAD_AFTER_RUN}


def _report(r: dict) -> str:
    t = r["trajectories"]
    rows_rms, rows_max = ([(name, [t[s][law][f"{metric}_deg"] for s in SPEEDS],
                            PAPER[metric][ref]) for name, law, ref in TABLE_ROWS]
                          for metric in ("rms", "max"))
    cases = (("paper-law", r["load"]), ("default", r["load_default"]),
             ("feed-fwd", r["load_ffwd"]), ("ILC", r["load_ilc"]))
    ilc = r["feedforward"]["ilc_rms_per_run"]
    ratio = [t[s]["tdesmc"]["rms_deg"] / t[s]["pid"]["rms_deg"] for s in SPEEDS]
    dratio = [t[s]["tdesmc_default"]["rms_deg"] / t[s]["pid"]["rms_deg"] for s in SPEEDS]
    lines = [
        _table("Table 2: RMS tracking error [deg]", rows_rms, SPEEDS), "",
        _table("Table 3: maximum tracking error [deg]", rows_max, SPEEDS), "",
        "Table 4: TDE-HTSMC RMS error on mid speed [deg]"
        + "".join(f"{name:>10}" for name, _ in cases) + f"{'paper':>10}",
        _load_row("  no load", [c["no_load"]["rms_deg"] for _, c in cases],
                  PAPER["load"]["no_load"]),
        _load_row("  added load (+118 %)", [c["added_load"]["rms_deg"] for _, c in cases],
                  PAPER["load"]["added_load"]),
        _load_row("  control input rise [A]", [c["added_load"]["delta_u_A"] for _, c in cases],
                  PAPER["load"]["delta_u_A"]),
        ("  (feed-forward: the profile learned on the model without the load; ILC: the load "
         f"from run {LOAD_AFTER_RUN + 1} of {ILC_RUNS})"), "",
        ("TDE-HTSMC (paper) / PID RMS: "
         + ", ".join(f"{s} {x:.1%}" for s, x in zip(SPEEDS, ratio, strict=True))
         + " (paper: 8-12 %)"),
        ("TDE-HTSMC (default) / PID RMS: "
         + ", ".join(f"{s} {x:.1%}" for s, x in zip(SPEEDS, dratio, strict=True))),
        (f"m-bar by the paper's rule: {r['tdesmc_params']['mbar']:.3g} A/(deg/s^2); "
         "PSO PID gains: " + ", ".join(f"{k} {v:.4g}" for k, v in r["pid_gains"].items())),
        (f"plain paper form (no extra filtering, m-bar 0.001) on mid: RMS "
         f"{r['plain_paper_form']['rms_deg']:.3f} deg, input noise "
         f"{r['plain_paper_form']['input_noise_A'] * 1000:.0f} mA"),
        (f"feed-forward law: the default with m-bar {ffwd.FFWD_TDESMC['mbar']:.3g}, its "
         "profile from ILC on the model; ILC RMS per run (run 1 without a profile):"),
        *(f"  {k:9}" + " ".join(f"{x:.3f}" for x in v) + f"  (last / first {v[-1] / v[0]:.2f})"
          for k, v in ilc.items()),
    ]
    return "\n".join(lines)


def _load_row(name: str, values: list[float], paper: float) -> str:
    return f"{name:48}" + "".join(f"{v:10.4f}" for v in values) + f"{paper:10.4f}"
