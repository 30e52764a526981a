"""Feed-forward profiles and ILC: the shipped rig in-process, the foreign plants through the device path.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Run: nice -n 10 .venv/bin/python benchmarks/studies/bench_ffwd.py [--json PATH]
[--parts design anatomy shipped foreign] [--plants kp duhem tanaka mas] [--out DIR] [--ilc-runs 10].

shipped (in-process, closed_loop.run, seconds): per speed the default law, the paper
preset, and the feed-forward law (smactl.study.ffwd.FFWD_TDESMC) with the profile
model_profile learns on the shipped model (noise seeds from 1101; evaluated on seed 1; the
load case runs the no-load profile: it does not know the load), the same profile under
the default law; then ILC on the simulated rig, ilc-runs runs on seeds 1.. from no profile,
with the added load from run 6 on.

foreign (each plant of sim/foreign as a device, -d external: smactl.sim.paced; about 10
minutes a plant): the wire characterized and fitted as `smactl autotune` does (kept in
DIR/<plant>: a rerun reuses them), the profiles learned on the FITTED plant (never the
foreign one), then on the device: the default law, the feed-forward law with its profile
and the default law with the same profile on the three trajectories, holds at 20/30/40
deg for the default and the feed-forward law, and ILC on the device (learn_on_device) per
speed from no profile, on mid continued with the load (the plant's --load server) from
run 6. Errors are theta_d minus the plant's true angle (the server's truth record).

design: choose_design's grid on the shipped model, the score of every candidate.

anatomy (in-process, about a minute): why the update is PI-type. The feed-forward law's
error without a profile on 8 noise seeds split into what repeats (the seeds' mean) and
what does not; the error's answer to a 0.05 A profile step at a third of mid (per A, the
mean over 6 seeds of the difference to the same seed without the step); and ILC from no
profile, 10 runs, P-type (T_I = 0) against the default design on 5 seed sequences, with
and without the load from run 6. docs/studies/2026-12-25-feedforward-ilc.md quotes these.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from dataclasses import replace

import numpy as np
from smactl.device import api
from smactl.sim import closed_loop
from smactl.sim.foreign import MODELS, ForeignPlant
from smactl.sim.plant import RigParams
from smactl.study import autotune, experiment, ffwd, tune

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from _common import Report, add_json_argument
from studies.bench_foreign import DEVICE_LIMITS

SPEEDS = ("low", "mid", "high")
LEARN_SEED = ffwd.MODEL_SEED + 1000
EVAL_SEED = 1
SETTLE_S = closed_loop.SETTLE_S
HOLD_ANGLES, HOLD_S, HOLD_SKIP_S = tune.HOLD_ANGLES, tune.HOLD_S, tune.HOLD_SKIP_S
WARM_S = 30.0  # the wire held at the start before the first run (it starts cold)
LOAD_AFTER_RUN = 5  # runs 1-5 without the load, from run 6 with it


def _stats(r: dict) -> dict:
    return {"rms_deg": round(float(r["rms"]), 4), "max_deg": round(float(r["max"]), 4)}


def shipped(ilc_runs: int) -> dict:
    """Every in-process figure on the shipped rig."""
    params = RigParams.from_file()
    out: dict = {"laws": {}, "ilc": {}}
    laws = out["laws"]
    profiles = {}
    for speed in SPEEDS:
        rig = ffwd.ModelRig(speed, params, "tdesmc", ffwd.FFWD_TDESMC)
        started = time.monotonic()
        profile, report = ffwd.model_profile(rig, seed=LEARN_SEED)
        profiles[speed] = profile
        rows = {"default": closed_loop.run("tdesmc", closed_loop.DEFAULT_TDESMC, speed),
                "paper": closed_loop.run("tdesmc", closed_loop.PAPER_TDESMC, speed),
                "ffwd_law_alone": closed_loop.run("tdesmc", ffwd.FFWD_TDESMC, speed),
                "ffwd": closed_loop.run("tdesmc", ffwd.FFWD_TDESMC, speed, ffwd=profile),
                "default_with_profile": closed_loop.run("tdesmc", closed_loop.DEFAULT_TDESMC,
                                                        speed, ffwd=profile)}
        laws[speed] = {k: _stats(v) for k, v in rows.items()}
        laws[speed]["model_runs"] = report["runs"]
        laws[speed]["model_s"] = round(time.monotonic() - started, 1)
        laws[speed]["max_u_A"] = round(float(np.max(rows["ffwd"]["u"])), 3)
    loaded = {"default": closed_loop.run("tdesmc", closed_loop.DEFAULT_TDESMC, "mid",
                                         load_change_tick=0),
              "ffwd": closed_loop.run("tdesmc", ffwd.FFWD_TDESMC, "mid", ffwd=profiles["mid"],
                                      load_change_tick=0)}
    out["load"] = {k: _stats(v) for k, v in loaded.items()}
    for speed in SPEEDS:
        for load in (False, True):
            rig = ffwd.ModelRig(speed, params, "tdesmc", ffwd.FFWD_TDESMC)
            design = ffwd.default_design("tdesmc", ffwd.FFWD_TDESMC, rig.i_max())
            _learner, stats = ffwd.learn_on_model(
                rig, design, ilc_runs, seed=EVAL_SEED, patience=None,
                load_after_run=LOAD_AFTER_RUN if load else None)
            out["ilc"][speed + (":load" if load else "")] = {
                "rms_per_run": [round(s[0], 4) for s in stats],
                "max_per_run": [round(s[1], 4) for s in stats]}
    return out


def design_grid() -> dict:
    params = RigParams.from_file()
    out = {}
    for speed in SPEEDS:
        rig = ffwd.ModelRig(speed, params, "tdesmc", ffwd.FFWD_TDESMC)
        design, scores = ffwd.choose_design(rig, runs=10, seed=LEARN_SEED)
        out[speed] = {"chosen": design.describe(),
                      "scores": [{k: v for k, v in s.items() if k != "design"} for s in scores]}
    return out


ANATOMY_SEEDS, STEP_SEEDS, ILC_SEQUENCES = range(1, 9), range(1, 7), (1, 11, 21, 31, 41)
STEP_A, STEP_AFTER_S = 0.05, (0.1, 0.2, 0.5, 1.0, 1.5, 2.0, 3.0)


def anatomy() -> dict:
    params = RigParams.from_file()
    out: dict = {"split": {}, "ilc": {}}
    for speed in SPEEDS:
        rig = ffwd.ModelRig(speed, params, "tdesmc", ffwd.FFWD_TDESMC)
        errors = np.array([r["theta_ref"] - r["theta_true"]
                           for r in (rig.run(None, s) for s in ANATOMY_SEEDS)])
        mean = errors.mean(axis=0)
        n = len(ANATOMY_SEEDS)
        out["split"][speed] = {
            "rms_deg": round(float(np.sqrt(np.mean(errors ** 2))), 4),
            "repeating_deg": round(float(np.sqrt(np.mean(mean ** 2))), 4),
            "not_repeating_deg": round(float(np.sqrt(np.mean((errors - mean) ** 2) * n
                                                     / (n - 1))), 4)}
        pi = ffwd.default_design("tdesmc", ffwd.FFWD_TDESMC, rig.i_max())
        for name, design in (("p_type", replace(pi, integral_s=0.0)), ("pi_type", pi)):
            for load in (False, True):
                ratios = []
                for seed in ILC_SEQUENCES:
                    learner, _ = ffwd.learn_on_model(
                        rig, design, 10, seed, patience=None,
                        load_after_run=LOAD_AFTER_RUN if load else None)
                    ratios.append(learner.history[-1] / learner.history[0])
                out["ilc"][f"{speed}{':load' if load else ''} {name}"] = {
                    "run10_over_run1_mean": round(float(np.mean(ratios)), 2),
                    "run10_over_run1_max": round(float(np.max(ratios)), 2)}
    rig = ffwd.ModelRig("mid", params, "tdesmc", ffwd.FFWD_TDESMC)
    ticks, at = rig.ticks(), rig.ticks() // 3
    step = ffwd.profile_of(np.where(np.arange(ticks) >= at, STEP_A, 0.0))
    answers = [((r["theta_ref"] - r["theta_true"]) - (b["theta_ref"] - b["theta_true"])) / STEP_A
               for r, b in ((rig.run(step, s), rig.run(None, s)) for s in STEP_SEEDS)]
    answer = np.mean(answers, axis=0)
    out["step_deg_per_A"] = {f"{t:g} s": round(float(answer[at + round(t * 1000)]), 3)
                             for t in STEP_AFTER_S}
    return out


class _Truth:
    """theta_d per device tick of one connection, for the errors against the truth."""

    def __init__(self, dev: api.Device):
        self.rows: dict[int, float] = {}
        dev.subscribe(self)

    def __call__(self, t) -> None:
        if "theta_d" in t.values:
            self.rows[t.tick] = t.values["theta_d"]


def _score(truth: np.ndarray, begin: int, theta_d: np.ndarray) -> dict:
    """RMS and max of theta_d against the truth; device tick k is the truth's k - 1.
    Ticks whose telemetry record was lost (a stalled host) are left out and counted."""
    theta = truth[begin - 1:begin - 1 + theta_d.size]
    err = theta_d[:theta.size] - theta
    kept = err[np.isfinite(err)]
    return {"rms_deg": round(float(np.sqrt(np.mean(kept ** 2))), 4),
            "max_deg": round(float(np.max(np.abs(kept))), 4), "lost": int(err.size - kept.size)}


def _scored(truth: np.ndarray, commanded: dict) -> dict:
    """Each commanded run scored against the true angle: holds peak-to-peak, trajectories
    as _score."""
    scores = {}
    for key, (begin, theta_d) in commanded.items():
        if "hold" in key:
            theta = truth[begin - 1:begin - 1 + theta_d.size]
            scores[key] = {"pp_deg": round(float(np.ptp(theta)), 4)}
        else:
            scores[key] = _score(truth, begin, theta_d)
    return scores


def _warmed(dev: api.Device, limits: dict) -> _Truth:
    """The device with limits set, no link watchdog and theta_d telemetry on, warmed at the
    preset start; returns the recorder of its true angle."""
    dev.params.write({"link_timeout_ms": 0, **limits})
    recorder = _Truth(dev)
    dev.start_telemetry(("theta_d",), 1)
    dev.hold(api.PRESET_START_DEG, settle_s=WARM_S)
    return recorder


def foreign_default(model: str, out: pathlib.Path) -> dict:
    """The default law's three trajectories and holds, and the feed-forward law's holds,
    on a fresh server of the plant (a rerun of foreign_plant's first part)."""
    limits = DEVICE_LIMITS.get(model, {})
    commanded = {}
    with ForeignPlant(model, False, 1, truth=True) as plant:
        with api.connect(plant.device) as dev:
            recorder = _warmed(dev, limits)
            for speed in SPEEDS:
                commanded[f"default/{speed}"] = _played(dev, recorder, speed, None)
            for name, m in (("default", closed_loop.DEFAULT_TDESMC["mbar"]),
                            ("ffwd", ffwd.FFWD_TDESMC["mbar"])):
                dev.params.set("mbar", m)
                for angle in HOLD_ANGLES:
                    commanded[f"{name}/hold{angle:g}"] = _hold(dev, recorder, angle)
        truth = plant.truth().astype(float)
    row = {"plant": model}
    row.update(_scored(truth, commanded))
    (out / model / "default_row.json").write_text(json.dumps(row, indent=2) + "\n")
    return row


def _fitted(model: str, where: pathlib.Path) -> RigParams:
    """The wire characterized and fitted as autotune does (reused when done)."""
    with ForeignPlant(model, False, 1) as plant, api.connect(plant.device) as dev:
        dev.params.write(DEVICE_LIMITS.get(model, {}))
        summary = autotune.stage_characterize(dev, where, None)
    fitted, _report = autotune.stage_fit(where, summary)
    return fitted


def _played(dev: api.Device, recorder, speed: str, profile) -> tuple[int, np.ndarray]:
    """One run (the law held the start for SETTLE_S first); its begin and theta_d."""
    recorder.rows = {}
    r = dev.run(speed, settle_s=SETTLE_S, ffwd=profile)
    rows = recorder.rows
    theta_d = np.array([rows.get(r.start_tick + k, np.nan) for k in range(r.ticks)])
    return r.start_tick, theta_d


def _hold(dev: api.Device, recorder, angle: float) -> tuple[int, np.ndarray]:
    recorder.rows = {}
    dev.hold(angle, settle_s=SETTLE_S)
    begin = dev.status()["tick"] + round(HOLD_SKIP_S * 1000)
    dev.keepalive(HOLD_S)
    return begin, np.full(round((HOLD_S - HOLD_SKIP_S) * 1000), angle)


def foreign_plant(model: str, out: pathlib.Path, ilc_runs: int) -> dict:
    where = out / model
    where.mkdir(parents=True, exist_ok=True)
    done = where / "ffwd_row.json"
    if done.exists():
        return json.loads(done.read_text())
    started = time.monotonic()
    fitted = _fitted(model, where)
    limits = DEVICE_LIMITS.get(model, {})
    profiles = {}
    for speed in SPEEDS:
        rig = ffwd.ModelRig(speed, fitted, "tdesmc", {**ffwd.FFWD_TDESMC, **(
            {"u_max": limits["i_max"]} if "i_max" in limits else {})})
        profiles[speed], _ = ffwd.model_profile(rig, seed=LEARN_SEED)
    mbar = {"default": closed_loop.DEFAULT_TDESMC["mbar"], "ffwd": ffwd.FFWD_TDESMC["mbar"]}
    row: dict = {"plant": model}
    commanded: dict[str, tuple[int, np.ndarray]] = {}
    ilc_runs_seen: dict[str, list] = {}
    with ForeignPlant(model, False, 1, truth=True) as plant:
        with api.connect(plant.device) as dev:
            recorder = _warmed(dev, limits)
            for name, m, with_profile in (("default", mbar["default"], False),
                                          ("ffwd", mbar["ffwd"], True),
                                          ("default_with_profile", mbar["default"], True)):
                dev.params.set("mbar", m)  # a runtime parameter: the wire stays warm
                for speed in SPEEDS:
                    print(f"{model}: {name} {speed}", file=sys.stderr, flush=True)
                    try:
                        commanded[f"{name}/{speed}"] = _played(
                            dev, recorder, speed, profiles[speed] if with_profile else None)
                    except api.DeviceFaultError as exc:
                        row.setdefault("faults", {})[f"{name}/{speed}"] = str(exc)
                        dev.clear_faults()
                if name != "default_with_profile":
                    for angle in HOLD_ANGLES:
                        commanded[f"{name}/hold{angle:g}"] = _hold(dev, recorder, angle)
            dev.params.set("mbar", mbar["ffwd"])
            design, _law = ffwd.device_design(dev)
            row["ilc_design"] = design.describe()
            learners = {}
            for speed in SPEEDS:
                seen = ilc_runs_seen.setdefault(speed, [])
                print(f"{model}: ILC {speed}", file=sys.stderr, flush=True)
                runs = LOAD_AFTER_RUN if speed == "mid" else ilc_runs
                try:
                    learners[speed] = ffwd.learn_on_device(
                        dev, speed, runs, design, SETTLE_S, patience=None,
                        progress=lambda j, run, seen=seen: (seen.append(run), print(
                            f"  run {j + 1}: {run.rms:.4f} (measured)", file=sys.stderr)))
                except (api.DeviceFaultError, ffwd.LostTelemetryError) as exc:
                    row.setdefault("faults", {})[f"ilc/{speed}"] = str(exc)
                    if isinstance(exc, api.DeviceFaultError):
                        dev.clear_faults()
        truth = plant.truth().astype(float)
    with ForeignPlant(model, True, 1, truth=True) as plant:
        with api.connect(plant.device) as dev:
            dev.params.write({"link_timeout_ms": 0, **limits, "mbar": mbar["ffwd"]})
            dev.hold(api.PRESET_START_DEG, settle_s=WARM_S)
            seen_load: list = []
            if "mid" in learners:
                try:
                    ffwd.learn_on_device(dev, "mid", ilc_runs - LOAD_AFTER_RUN, design,
                                         SETTLE_S, patience=None, learner=learners["mid"],
                                         progress=lambda j, run: seen_load.append(run))
                except (api.DeviceFaultError, ffwd.LostTelemetryError) as exc:
                    row.setdefault("faults", {})["ilc/mid:load"] = str(exc)
        truth_load = plant.truth().astype(float)
    row.update(_scored(truth, commanded))
    row["ilc"] = {}
    for speed, seen in ilc_runs_seen.items():
        per_run = [_score(truth, r.start_tick, r.data[:, 0]) for r in seen]
        if speed == "mid":
            per_run += [_score(truth_load, r.start_tick, r.data[:, 0]) for r in seen_load]
        row["ilc"][speed] = {"rms_per_run": [s["rms_deg"] for s in per_run],
                             "max_per_run": [s["max_deg"] for s in per_run],
                             "rms_meas_per_run": [round(r.rms, 4) for r in
                                                  seen + (seen_load if speed == "mid" else [])],
                             "max_u_per_run": [round(r.max_u, 3) for r in
                                               seen + (seen_load if speed == "mid" else [])]}
    row["wall_s"] = round(time.monotonic() - started, 1)
    done.write_text(json.dumps(row, indent=2) + "\n")
    return row


def _ratio_line(name: str, ours, ref) -> str:
    return f"{name}: " + " / ".join(f"{o:.4f} ({o / r:.2f}x)" for o, r in zip(ours, ref, strict=True))


def print_shipped(s: dict) -> list[str]:
    paper = experiment.PAPER
    lines = ["shipped rig, RMS [deg] low / mid / high (max), seed 1:"]
    for law in ("default", "paper", "ffwd_law_alone", "ffwd", "default_with_profile"):
        rms = [s["laws"][v][law]["rms_deg"] for v in SPEEDS]
        mx = [s["laws"][v][law]["max_deg"] for v in SPEEDS]
        lines.append(f"  {law:22} " + " / ".join(f"{x:.4f}" for x in rms)
                     + "  (" + " / ".join(f"{x:.3f}" for x in mx) + ")")
    lines.append("  paper TDE-HTSMC        " + " / ".join(f"{x:.4f}" for x in paper["rms"]["tdesmc"])
                 + "  (" + " / ".join(f"{x:.3f}" for x in paper["max"]["tdesmc"]) + ")")
    ff = [s["laws"][v]["ffwd"] for v in SPEEDS]
    meets = all(f["rms_deg"] <= p and f["max_deg"] <= q for f, p, q in
                zip(ff, paper["rms"]["tdesmc"], paper["max"]["tdesmc"], strict=True))
    lines.append(f"  load (mid, profile learned without it): default {s['load']['default']['rms_deg']:.4f}, "
                 f"ffwd {s['load']['ffwd']['rms_deg']:.4f} (paper {paper['load']['added_load']})")
    meets = meets and s["load"]["ffwd"]["rms_deg"] <= paper["load"]["added_load"]
    lines.append(f"  feed-forward law meets the paper's TDE-HTSMC RMS, max and load: {meets}")
    lines.append("ILC on the simulated rig, RMS per run (load from run 6 on ':load'):")
    for key, v in s["ilc"].items():
        h = v["rms_per_run"]
        lines.append(f"  {key:9} " + " ".join(f"{x:.3f}" for x in h)
                     + f"  run {len(h)} / run 1 = {h[-1] / h[0]:.2f}, worst after run 5 "
                       f"{max(h[5:] or h) / h[0]:.2f}")
    return lines


def print_foreign(rows: list[dict]) -> list[str]:
    lines = ["foreign plants (errors against the true angle), RMS low / mid / high, "
             "holds p-p 20 / 30 / 40:"]
    for r in rows:
        for law in ("default", "ffwd", "default_with_profile"):
            rms = [r.get(f"{law}/{v}", {}).get("rms_deg", float("nan")) for v in SPEEDS]
            holds = [r.get(f"{law}/hold{a:g}", {}).get("pp_deg") for a in HOLD_ANGLES]
            hold_text = " / ".join(f"{x:.3f}" for x in holds) if None not in holds else "-"
            lines.append(f"  {r['plant']:7} {law:22} " + " / ".join(f"{x:.4f}" for x in rms)
                         + f"   holds {hold_text}")
        ratios = [r[f"ffwd/{v}"]["rms_deg"] / r[f"default/{v}"]["rms_deg"]
                  if f"ffwd/{v}" in r and f"default/{v}" in r else float("inf") for v in SPEEDS]
        holds_ok = all(r[f"ffwd/hold{a:g}"]["pp_deg"] <= r[f"default/hold{a:g}"]["pp_deg"]
                       for a in HOLD_ANGLES)
        lines.append("    ffwd / default RMS " + " / ".join(f"{x:.2f}" for x in ratios)
                     + f" (<= 0.8: {all(x <= 0.8 for x in ratios)}); holds no worse: {holds_ok}")
        for speed, v in r.get("ilc", {}).items():
            h = v["rms_per_run"]
            lines.append(f"    ILC {speed:4} " + " ".join(f"{x:.3f}" for x in h)
                         + f"  last / first {h[-1] / h[0]:.2f}")
        if "faults" in r:
            lines.append(f"    faults: {r['faults']}")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="+", choices=("design", "anatomy", "shipped", "foreign",
                                                   "foreign-default"),
                    default=["shipped", "foreign"])
    ap.add_argument("--plants", nargs="+", choices=MODELS, default=list(MODELS))
    ap.add_argument("--out", default="out/bench_ffwd", type=pathlib.Path,
                    help="the foreign plants' characterizations, fits and rows")
    ap.add_argument("--ilc-runs", type=int, default=10)
    add_json_argument(ap)
    args = ap.parse_args()
    report = Report(args)
    started = time.monotonic()
    if "design" in args.parts:
        grid = report.add("design", design_grid(), show=False)
        for speed, g in grid.items():
            print(f"design, {speed}: chosen {g['chosen']}")
            for s in sorted(g["scores"], key=lambda s: s["score"])[:5]:
                print(f"   {s}")
    if "anatomy" in args.parts:
        a = report.add("anatomy", anatomy(), show=False)
        print(json.dumps(a, indent=1), flush=True)
    if "shipped" in args.parts:
        s = report.add("shipped", shipped(args.ilc_runs), show=False)
        print("\n".join(print_shipped(s)), flush=True)
    if "foreign" in args.parts:
        rows = [foreign_plant(m, args.out, args.ilc_runs) for m in args.plants]
        report.add("foreign", rows, show=False)
        print("\n".join(print_foreign(rows)))
    if "foreign-default" in args.parts:
        report.add("foreign_default", [foreign_default(m, args.out) for m in args.plants])
    report.add("wall_s", round(time.monotonic() - started, 1))
    report.write()
    return 0


if __name__ == "__main__":
    sys.exit(main())
