"""The feed-forward profile: ffwd_at() against a reference, the host's Profile bit-exact with
it, the laws adding it outside the TDE history and inside the output limit, the simulated
loop playing it, and the profile's validation and CSV form.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

import math
import pathlib
import re
from fractions import Fraction

import numpy as np
import pytest
from smactl._native._smaplant import ffi as sim_ffi
from smactl._native._smaplant import lib as sim_lib
from smactl.sim import closed_loop
from smactl.sim.gains import LsmcGains, Measurement, PidGains, TdesmcGains
from smactl.sim.native import Law
from smactl.wire.errors import BadInputError
from smactl.wire.ffwd import CAPACITY, KNOT_SCALE, Profile
from smactl.wire.fixedpoint import to_q16

ROOT = pathlib.Path(__file__).resolve().parents[1]
HOLD = 30.0
KNOT_MAX = 2 * KNOT_SCALE


def c_ffwd_at(knots, shift: int, first: int, n: int) -> np.ndarray:
    """ffwd_at(knots, len(knots), shift, first + k) for k < n, from the C."""
    buf = sim_ffi.new("int16_t[]", [int(k) for k in knots] or [0])
    out = np.empty(n, dtype=np.int32)
    sim_lib.ffwd_at_batch(buf, len(knots), shift, first, n, sim_ffi.from_buffer("int32_t[]", out))
    return out


def reference(knots, shift: int, tick: int) -> int:
    """The profile at tick in Q16.16, from its definition: the knots 2^shift ticks apart,
    the straight line between two, rounded to the nearest (halves up), the last held."""
    if not knots:
        return 0
    at = Fraction(tick, 1 << shift)
    if at >= len(knots) - 1:
        return 8 * knots[-1]
    i = math.floor(at)
    value = 8 * (knots[i] + (knots[i + 1] - knots[i]) * (at - i))
    return math.floor(value + Fraction(1, 2))


@pytest.mark.parametrize("shift", [4, 5])
@pytest.mark.parametrize("count", [0, 1, 2, 9])
def test_ffwd_at_matches_its_definition(shift, count):
    """Every tick over the knots and past the end, with the int16 extremes and negative
    steps. Mutations caught: `i + 1u >= count` as `i >= count` (interpolates towards a
    knot past the end), the rounding half dropped (off by one at odd ramps), the last
    knot not held (0 after the end), a shift of 4 for both knot spacings."""
    rng = np.random.default_rng(count * 10 + shift)
    knots = [int(k) for k in rng.integers(-32768, 32768, count)]
    if count > 2:
        knots[1:3] = [-32768, 32767]
    n = (count + 3) << shift
    want = [reference(knots, shift, t) for t in range(n)]
    assert c_ffwd_at(knots, shift, 0, n).tolist() == want
    # Far past the end (a long run): still the last knot, no wrap-around of the index.
    far = c_ffwd_at(knots, shift, 0xFFFFFFFF - 40, 40).tolist()
    assert far == [reference(knots, shift, 0xFFFFFFFF - 40)] * 40


@pytest.mark.parametrize("knot_ticks", [16, 32])
def test_profile_at_ticks_is_bit_exact_with_the_c(knot_ticks):
    """Profile.at_ticks_q16 (numpy) equals ffwd_at tick for tick, over the profile and
    past it, and at_ticks is the same divided by 2^16. Mutations caught: the numpy
    rounding half dropped, the shift taken as 4 for 32-tick knots."""
    rng = np.random.default_rng(knot_ticks)
    p = Profile.from_amps(rng.uniform(-2.0, 2.0, 300), knot_ticks)
    n = p.ticks + 3 * knot_ticks
    c = c_ffwd_at(p.knots, knot_ticks.bit_length() - 1, 0, n)
    assert np.array_equal(p.at_ticks_q16(n), c)
    assert np.array_equal(p.at_ticks(n), c / 65536.0)
    one = Profile.from_amps([-0.75], knot_ticks)
    assert np.array_equal(one.at_ticks_q16(50), c_ffwd_at(one.knots, 4, 0, 50))


@pytest.mark.parametrize("law", ["tdesmc", "lsmc", "pid"])
def test_a_zero_profile_leaves_the_closed_loop_as_without_one(law):
    """Bit-exact, in u and in the plant. Mutation caught: ffwd_at's rounding half as
    1 << shift (every tick 1/65536 A more)."""
    gains = closed_loop.DEFAULT_TDESMC if law == "tdesmc" else None
    plain = closed_loop.run(law, gains, "high", ticks=3000)
    zero = closed_loop.run(law, gains, "high", ticks=3000, ffwd=Profile.from_amps([0.0] * 200))
    assert np.array_equal(plain["u_q16"], zero["u_q16"])
    assert np.array_equal(plain["theta_true"], zero["theta_true"])


def test_the_loop_plays_the_profile_from_t0_clamped_by_the_output_limit():
    """A PID with no gains outputs only the profile: u is the profile as the firmware plays
    it from t = 0, clamped to [0, u_max], whatever it asks (up to 2 A and below 0).
    Mutations caught: the loop's tick counted from the settle's start (the profile runs
    early by the settle time), the profile added after the output limit (u above u_max or
    below 0), the shift not passed to the loop (16 ms spacing played for 32 ms knots)."""
    p = Profile.from_amps(2.0 * np.sin(np.arange(120) / 7.0), 32)
    u_max = 1.5
    zero = {"kp": 0.0, "ki": 0.0, "kd": 0.0, "u_max": u_max, "deriv_cutoff": None}
    out = closed_loop.run("pid", zero, "mid", ticks=p.ticks + 200, settle_s=1.0, ffwd=p)
    want = np.clip(p.at_ticks_q16(p.ticks + 200), 0, to_q16(u_max))
    assert np.array_equal(out["u_q16"], want)
    assert want.max() == to_q16(u_max) and want.min() == 0


def steps(c: Law, ffwd_a: float, n: int, error: float = 0.1) -> list[int]:
    c.state.ffwd = to_q16(ffwd_a)
    return [c.step_raw(to_q16(HOLD), 0, 0, to_q16(HOLD - error)) for _ in range(n)]


def tde_law(cls, start_a: float) -> Law:
    c = Law(cls(mbar=6e-4, eta_hz=20.0, meas=Measurement(1, 5.0, 8)))
    c.reset(HOLD - 0.1, start_a)
    return c


@pytest.mark.parametrize("cls", [TdesmcGains, LsmcGains])
def test_the_profile_shows_in_u_one_for_one_and_stays_out_of_the_tde_history(cls):
    """At a fixed angle (so that both runs measure the same), a constant profile c moves
    every output by exactly c, over five delays n = 8: the TDE does not absorb it (it would
    take it back after n ticks) nor count it twice (2c after n ticks). Mutations caught:
    tde_record storing u instead of u - ff (the history holds the profile: 2c), lsmc
    passing 0 to tde_step instead of its ffwd (no shift at all)."""
    plain = steps(tde_law(cls, 0.8), 0.0, 40)
    shifted = steps(tde_law(cls, 0.8), 0.5, 40)
    assert plain[-1] > plain[0]  # the feedback moves: the test sees more than a constant
    assert [b - a for a, b in zip(plain, shifted, strict=True)] == [to_q16(0.5)] * 40


@pytest.mark.parametrize("cls", [TdesmcGains, LsmcGains])
def test_a_reset_under_a_profile_is_bumpless(cls):
    """The caller sets ffwd, then resets with the applied output u that includes it (a
    mode change while a profile plays): at the reference, the output stays u over five
    delays. Mutation caught: tde_reset putting u (not u - ffwd) into the history and
    eta-hat (u + ffwd for the first n ticks)."""
    c = Law(cls(mbar=6e-4, eta_hz=20.0, meas=Measurement(1, 5.0, 8)))
    c.state.ffwd = to_q16(0.5)
    c.reset(HOLD, 1.1)
    assert steps(c, 0.5, 40, error=0.0) == [to_q16(1.1)] * 40


def test_pid_adds_the_profile_after_its_sum_and_takes_over_bumplessly():
    """From no current, u moves by exactly the profile; from a held current, the takeover
    back-calculates the integral less the profile, so the first output is the held one.
    Mutation caught: the takeover's `- c->ffwd` dropped (the first output jumps by c)."""
    def pid(start_a: float) -> Law:
        c = Law(PidGains(meas=Measurement(1, 5.0, 1)))
        c.reset(HOLD - 0.1, start_a)
        return c

    plain, shifted = steps(pid(0.0), 0.0, 30), steps(pid(0.0), 0.4, 30)
    assert [b - a for a, b in zip(plain, shifted, strict=True)] == [to_q16(0.4)] * 30
    held = steps(pid(0.8), 0.4, 30)
    assert held[0] == steps(pid(0.8), 0.0, 1)[0]
    assert held == steps(pid(0.8), 0.0, 30)


@pytest.mark.parametrize("make", ["tdesmc", "pid"])
def test_the_output_limit_applies_to_the_profile_and_the_law_together(make):
    """A 2 A profile (FFWD_KNOT_MAX) with a law pushing up reaches exactly u_max, never
    more; a -2 A one reaches 0, never less (the TDE then records the clamped output less
    the profile, its anti-windup, and eases off). Mutations caught: the profile added
    after output_limit_apply in pid_step or tde_step (u_max + 2 A)."""
    def law() -> Law:
        if make == "pid":
            c = Law(PidGains(meas=Measurement(1, 5.0, 1)))
        else:
            c = tde_law(TdesmcGains, 1.2)
        c.reset(HOLD - 0.1, 1.2)
        return c

    up, down = steps(law(), 2.0, 50, error=0.5), steps(law(), -2.0, 50, error=-0.5)
    assert max(up) == to_q16(2.0) and min(down) == 0


@pytest.mark.parametrize("amps, knot_ticks, message", [
    ([], 16, "1 to 4096 knots"),
    ([0.0] * (CAPACITY + 1), 16, "1 to 4096 knots"),
    ([[0.0, 1.0]], 16, "1 to 4096 knots"),
    ([0.0, float("nan")], 16, "knot 1"),
    ([float("inf")], 16, "knot 0"),
    ([0.0, 2.0001], 16, "within +-2 A"),
    ([-2.0001], 16, "within +-2 A"),
    ([0.0], 20, "16 or 32"),
])
def test_from_amps_refuses_what_the_firmware_cannot_play(amps, knot_ticks, message):
    """One-line ValueError naming the rule. Mutations caught: the +-2 A check dropped
    (2.0001 A quantises to a valid int16), the capacity check off by one, NaN let
    through to the rounding (np.rint(nan) cast to int16 is arbitrary)."""
    with pytest.raises(ValueError, match=re.escape(message)) as err:
        Profile.from_amps(amps, knot_ticks)
    assert "\n" not in str(err.value)


def test_from_amps_rounds_to_the_nearest_knot_and_from_ticks_samples_the_knots():
    """Mutations caught: truncation instead of rounding (0.99999/8192 A to 0), from_ticks
    sampling every tick or at knot ends."""
    p = Profile.from_amps([2.0, -2.0, 0.99999 / KNOT_SCALE, -1.5 / KNOT_SCALE])
    assert p.knots.tolist() == [KNOT_MAX, -KNOT_MAX, 1, -2]
    assert p.ticks == 64 and not p.knots.flags.writeable
    per_tick = np.linspace(0.0, 1.0, 100)
    q = Profile.from_ticks(per_tick, 32)
    assert q.knot_ticks == 32 and np.array_equal(q.amps, np.rint(per_tick[::32] * 8192) / 8192)
    # A ramp through the knots plays back as the ramp within a knot's quantum.
    assert np.max(np.abs(q.at_ticks(97) - per_tick[:97])) <= 0.5 / KNOT_SCALE + 1e-12


@pytest.mark.parametrize("knot_ticks", [16, 32])
def test_the_csv_round_trip_is_exact(tmp_path, knot_ticks):
    """save then load gives the same knots and spacing. Mutation caught: currents
    written with 4 decimals (1/8192 A needs 13 bits), t written at 16 ms for 32 ms
    knots."""
    rng = np.random.default_rng(knot_ticks)
    p = Profile.from_amps(rng.uniform(-2, 2, 500), knot_ticks)
    path = tmp_path / "ffwd.csv"
    p.save(path)
    assert path.read_text().splitlines()[:2] == ["t,current", f"0.000,{float(p.amps[0])!r}"]
    assert Profile.load(path) == p


@pytest.mark.parametrize("text, message", [
    ("time,current\n0,1\n", ":1: the header must be t,current"),
    ("t,current\n0,1\n0.016,1,2\n", ":3: want t,current, not 3 cells"),
    ("t,current\n0,1\n0.016,nan\n", ":3: current 'nan' is not a finite number"),
    ("t,current\n0,1\n0.016,1_0\n", ":3: current '1_0' is not a finite number"),
    ("t,current\n0,1\n0.016,2.5\n", ":3: current 2.5 A outside"),
    ("t,current\n0,1\n0.020,1\n", ":3: t 0.02 s: knots lie 0.016 or 0.032 s apart"),
    ("t,current\n0,1\n0.016,1\n0.040,1\n", ":4: t 0.04 s, want 0.032 s"),
    ("t,current\n0.016,1\n0.032,1\n", ":2: t 0.016 s, want 0 s"),
    ("t,current\n", ": no knots"),
    ("t,current\n" + "".join(f"{k * 0.016:.3f},0\n" for k in range(CAPACITY + 1)),
     f":{CAPACITY + 2}: more than 4096 knots"),
])
def test_load_refuses_a_bad_file_naming_the_line(tmp_path, text, message):
    """BadInputError (exit code 12), one line, file and line named. Mutations caught: the
    spacing checked against the first interval only (a later 24 ms gap accepted), t0 not
    required to be 0, strict.finite replaced by float() (1_0 and nan accepted)."""
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(BadInputError, match=re.escape(message)) as err:
        Profile.load(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_profile_is_public_where_the_api_and_sitl_are():
    """Mutation caught: the export dropped from smactl.api (test_host_floors checks the
    two lists agree; this that the name is there)."""
    import smactl.api
    import smactl.sitl

    assert smactl.api.Profile is Profile and smactl.sitl.Profile is Profile
    assert "Profile" in smactl.api.__all__ and "Profile" in smactl.sitl.__all__


def test_make_size_reports_the_profiles_ram_from_the_board_image():
    """The board image reserves exactly CAPACITY int16 knots, and a 60 s profile takes
    60000 / 16 of them at 16 ms. Mutations caught: the knots counted as bytes (half the
    capacity), the 60 s figure taken at 32 ms for both spacings."""
    import size  # firmware/tools, on pytest's pythonpath

    ram = size.profile_ram(str(ROOT / "build" / "stm32f4" / "smactl.elf"))
    assert ram["bytes"] == 2 * CAPACITY and ram["capacity_knots"] == CAPACITY
    assert ram["knots_for_seconds"] == {"16": 3750, "32": 1875}
    assert ram["bytes_for_seconds"] == {"16": 7500, "32": 3750}
