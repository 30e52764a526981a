"""`smactl experiment robustness`: PSO-PID against the default TDE-HTSMC over the plant family.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

For the shipped rig and every file in sim/variants/, both laws are tuned on that plant by
their own rules (the PID by the paper's PSO on the MSE, the TDE-HTSMC by tune.tune_tdesmc,
its hold band from the sensor noise measured at rest), then run on the three trajectories,
the added-load case and a hold at 20, 30 and 40 deg. Writes DIR/results.json, DIR/table.md
and DIR/robustness.png. Errors are against the true simulated angle.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from dataclasses import dataclass

import numpy as np

from smactl.sim.plant import RigParams, load_variant, variant_files
from smactl.study import executor, tune

SPEEDS = ("low", "mid", "high")
HOLD_ANGLES, HOLD_S, HOLD_SKIP_S = tune.HOLD_ANGLES, tune.HOLD_S, tune.HOLD_SKIP_S
SHIPPED = "shipped"


@dataclass
class _Run:
    """One closed loop in a worker: what it is, its result is a small dict."""

    law: str
    gains: dict
    what: str          # a speed, "load" or "hold<angle>"
    params: RigParams

    def __call__(self) -> dict:
        if self.what.startswith("hold"):
            angle = float(self.what[4:])
            return {"pp_deg": tune.hold_pp_deg(self.law, self.gains, angle, self.params)}
        r = tune.run_case(self.law, self.gains, self.what, params=self.params)
        return {"rms_deg": r["rms"], "max_deg": r["max"]}


def _call(run: _Run) -> dict:
    return run()


def _family(names: list[str] | None) -> dict[str, tuple[RigParams, str]]:
    family = {SHIPPED: (RigParams.from_file(), "the shipped rig, sim/params.toml")}
    for name, path in variant_files().items():
        family[name] = load_variant(path)
    if names:
        unknown = sorted(set(names) - set(family))
        if unknown:
            raise ValueError(f"unknown variant(s): {', '.join(unknown)}")
        family = {n: family[n] for n in family if n in names}
    return family


def _evaluate(pool: executor.Pool, params: RigParams, gains: dict[str, dict]) -> dict:
    whats = [*SPEEDS, "load", *(f"hold{a:g}" for a in HOLD_ANGLES)]
    runs = [_Run(law, gains[law], w, params) for law in ("tdesmc", "pid") for w in whats]
    out = pool.map(_call, runs)
    res: dict = {}
    for run, r in zip(runs, out, strict=True):
        res.setdefault(run.law, {})[run.what] = r
    entry = {law: {s: res[law][s] for s in SPEEDS} | {"load": res[law]["load"]}
             for law in ("tdesmc", "pid")}
    holds = {law: [res[law][f"hold{a:g}"]["pp_deg"] for a in HOLD_ANGLES] for law in res}
    entry["hold_pp_deg"] = {law: max(v) for law, v in holds.items()}
    entry["hold_pp_by_angle_deg"] = {law: dict(zip((f"{a:g}" for a in HOLD_ANGLES), v, strict=True))
                                     for law, v in holds.items()}
    return entry


def run_robustness(args: argparse.Namespace) -> int:
    family = _family(args.variants)  # before anything is written
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    from tqdm import tqdm

    results: dict = {"variants": {}}
    tde_stages = len(tune.TDESMC_SWARMS) * args.tde_iterations
    stages = len(family) * (args.pid_iterations + tde_stages + 2)
    with executor.pool(args.jobs, args.scheduler) as pool:
        bar = tqdm(total=stages, desc="robustness", unit="it", file=sys.stderr, mininterval=1.0)

        def progress(_it: int, _best: float) -> None:
            bar.update(1)

        for name, (params, reason) in family.items():
            bar.set_postfix_str(f"{name}: PID PSO")
            pid, _ = tune.tune_pid(pool.map, args.seed, args.pid_iterations, progress=progress,
                                   params=params)
            bar.update(1)
            bar.set_postfix_str(f"{name}: TDE-HTSMC PSO")
            band = tune.hold_band_for(params, args.seed)
            reference = tune.case_rms("pid", pid, args.seed, params)
            tde, _ = tune.tune_tdesmc(pool.map, args.seed, args.tde_iterations, reference,
                                      progress=progress, fixed={"hold_band": band},
                                      params=params)
            bar.update(1)
            bar.set_postfix_str(f"{name}: runs")
            entry = _evaluate(pool, params, {"tdesmc": tde, "pid": pid})
            entry["reason"] = reason
            entry["gains"] = {"tdesmc": tde, "pid": {k: pid[k] for k in ("kp", "ki", "kd")}}
            results["variants"][name] = entry
        results["executor"] = pool.where
    bar.close()
    results["elapsed_s"] = round(time.monotonic() - started, 1)
    results["settings"] = {"seed": args.seed, "pid_iterations": args.pid_iterations,
                           "tde_iterations": args.tde_iterations, "hold_s": HOLD_S,
                           "hold_pp_after_s": HOLD_SKIP_S,
                           "errors_against": "true simulated angle"}
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    table = _table(results)
    (out / "table.md").write_text(table + "\n")
    print(table)
    _figure(out / "robustness.png", results)
    print(f"\nwrote {out / 'results.json'}, table.md and robustness.png "
          f"({results['elapsed_s']} s)")
    return 0


def _table(results: dict) -> str:
    head = ("| variant | TDE RMS low / mid / high [deg] | PID RMS low / mid / high [deg] "
            "| TDE/PID | load rise TDE | hold p-p TDE / PID [deg] |")
    lines = [head, "|" + "---|" * 6]
    for name, v in results["variants"].items():
        t, p = v["tdesmc"], v["pid"]
        ratio = " / ".join(f"{t[s]['rms_deg'] / p[s]['rms_deg']:.2f}" for s in SPEEDS)
        rise = t["load"]["rms_deg"] / t["mid"]["rms_deg"] - 1.0
        lines.append(
            f"| {name} | " + " / ".join(f"{t[s]['rms_deg']:.3f}" for s in SPEEDS)
            + " | " + " / ".join(f"{p[s]['rms_deg']:.3f}" for s in SPEEDS)
            + f" | {ratio} | {rise:+.0%} | {v['hold_pp_deg']['tdesmc']:.3f} / "
            f"{v['hold_pp_deg']['pid']:.3f} |")
    return "\n".join(lines)


def _figure(path: pathlib.Path, results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results["variants"])
    x = np.arange(len(names))
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for i, s in enumerate(SPEEDS):
        ratio = [v["tdesmc"][s]["rms_deg"] / v["pid"][s]["rms_deg"]
                 for v in results["variants"].values()]
        ax1.bar(x + (i - 1) * 0.27, ratio, 0.27, label=s)
    ax1.axhline(1.0, color="k", lw=0.8)
    ax1.axhline(0.5, color="k", lw=0.8, ls="--")
    ax1.set_ylabel("RMS error, TDE-HTSMC / PSO-PID")
    ax1.legend(title="trajectory")
    for i, law in enumerate(("tdesmc", "pid")):
        ax2.bar(x + (i - 0.5) * 0.4, [v["hold_pp_deg"][law] for v in results["variants"].values()],
                0.4, label={"tdesmc": "TDE-HTSMC (default)", "pid": "PSO-PID"}[law])
    ax2.axhline(0.1, color="k", lw=0.8, ls="--")
    ax2.set_ylabel("hold peak-to-peak [deg]\n(worst of 20/30/40 deg)")
    ax2.set_xticks(x, names, rotation=30, ha="right")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
