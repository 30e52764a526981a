"""The firmware's feed-forward player over the wire: loading a profile (every bad chunk
refused, nothing changed), playing it in step with each mode's reference, tick by tick,
inside the output limit, and stopping with the run.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

A lockstep SITL whose plant is the tick gate (tests/tick_gate.py) answers one ADC code
(30 deg): the device runs exactly the ticks the test hands out, so every tick's telemetry
is compared with Profile.at_ticks_q16, the host's bit-exact copy of ffwd_at. With the PID's
gains zero and no slew limit the law's output is the profile alone, clamped to [0, i_max].
"""

import numpy as np
import pytest
from smactl.wire import codec as p
from smactl.wire.ffwd import KNOT_SCALE, Profile
from tick_gate import gated_sitl

SIGNALS = ("theta_d", "u", "state", "mode", "fault", "ffwd")
ANGLE = 30.0  # what the gate's ADC code reads as (adc_zero_angle)
KNOT_MAX = 2 * KNOT_SCALE  # FFWD_KNOT_MAX
CHUNK = p.SCHEMA["protocol"]["ffwd_chunk"]
RUNNING = p.STATES.index("running")
# A ramp up and down, within i_max = 2 A, with a negative knot the clamp takes to 0.
PROFILE = Profile(np.array([4000, 8000, 12000, 6000, -3000, 2000, 9000], dtype=np.int16), 16)


class Gated:
    """The device's client and its tick gate: commands run while ticks are handed out."""

    def __init__(self, client, gate):
        self.c, self.gate = client, gate

    def command(self, name: str, **args) -> dict:
        return self.gate.run_while(lambda: self.c.command(name, **args))

    def set(self, name: str, value) -> int:
        return self.gate.run_while(self.c.set, name, value)

    def load(self, profile: Profile, hold_ticks: int = 0) -> None:
        self.command("ffwd_clear", knot_ticks=profile.knot_ticks, hold_ticks=hold_ticks)
        knots = profile.knots.tolist()
        for offset in range(0, len(knots), CHUNK):
            self.command("ffwd_append", offset=offset, knots=knots[offset:offset + CHUNK])

    def ticks(self, n: int) -> list:
        """Hand out n ticks; the telemetry of every tick up to the last, in order."""
        last = self.gate.run(n)
        frames = []
        while not frames or frames[-1].tick < last:
            frames.append(self.c.telemetry.get(timeout=30))
        return [f for f in frames if f.tick <= last]

    def drain(self) -> None:
        """Forget the telemetry of the ticks handed out so far."""
        self.ticks(1)


@pytest.fixture
def dev():
    with gated_sitl() as (sitl, gate):
        c = sitl.client()
        for name, value in (("link_timeout_ms", 0), ("adc_zero_angle", ANGLE), ("law", "pid"),
                            ("pid_kp", 0), ("pid_ki", 0), ("pid_kd", 0), ("slew_max", 0),
                            ("telem_decimation", 1)):
            c.set(name, value)
        c.command("hold", angle=p.to_q16(ANGLE))
        c.set("telem_signals", p.signal_mask(SIGNALS))
        gate.hold()
        d = Gated(c, gate)
        d.drain()
        yield d


def played(profile: Profile, ticks) -> np.ndarray:
    """What the firmware must play at these profile ticks (negative: before tick 0)."""
    ticks = np.asarray(ticks)
    return profile.at_ticks_q16(int(ticks.max()) + 1)[np.maximum(ticks, 0)]


def check_plays(frames, profile: Profile, start: int, i_max: float = 2.0) -> None:
    """Each running frame's ffwd is the profile at its tick less start (the first knot
    before), and u is that clamped to [0, i_max]."""
    run = [f for f in frames if f.raw["state"] == RUNNING]
    assert run, "no running tick"
    want = played(profile, [f.tick - start for f in run])
    assert [f.raw["ffwd"] for f in run] == want.tolist()
    clamp = np.clip(want, 0, p.to_q16(i_max))
    assert [f.raw["u"] for f in run] == clamp.tolist()


def start_running(d: Gated) -> int:
    """arm and run; the device tick of the reference's tick 0 (reference_start)."""
    d.command("arm")
    return d.command("run")["tick"] + 1


def test_a_trajectory_plays_the_profile_tick_for_tick_after_hold_ticks(dev):
    """traj mode: the first knot for hold_ticks of the queue (a settling move), then the
    profile from the queue's tick hold_ticks, its last knot held after its end, in u one
    for one. Mutations caught: the player's clock one tick off the reference's
    (reference_elapsed's `tick - traj_start` as `tick - traj_start + 1`), hold_ticks
    ignored, control_step not passing ffwd to the law (u stays 0), the capacity passed to
    ffwd_at as the count (zeros after the end instead of the last knot)."""
    hold = 37
    dev.set("mode", "traj")
    dev.command("traj_append", to=p.to_q16(ANGLE), ticks=hold)
    dev.command("traj_append", to=p.to_q16(ANGLE + 1), ticks=100)
    dev.load(PROFILE, hold_ticks=hold)
    dev.set("ffwd", "on")
    start = start_running(dev) + hold
    frames = dev.ticks(hold + PROFILE.ticks + 50)
    check_plays(frames, PROFILE, start)
    assert frames[-1].raw["ffwd"] == int(PROFILE.knots[-1]) * 8


def test_a_stream_plays_the_profile_from_its_first_setpoint(dev):
    """stream mode: the first knot while the stream holds before its first setpoint, then
    the profile from that setpoint's tick. Mutation caught: the stream's start tick not
    recorded when it primes (reference.c), so the profile plays from the mode's tick 0."""
    dev.set("mode", "stream")
    dev.load(PROFILE)
    dev.set("ffwd", "on")
    start_running(dev)
    now = dev.command("heartbeat")["tick"]
    first = now + 40
    angles = [p.to_q16(ANGLE + 0.001 * i) for i in range(p.SCHEMA["protocol"]["stream_max"])]
    for k in range(3):
        dev.command("stream", start_tick=first + k * len(angles), angles=angles)
    frames = dev.ticks(200)
    check_plays(frames, PROFILE, first)
    assert any(f.tick < first for f in frames if f.raw["state"] == RUNNING)


def test_hold_and_open_loop_play_no_profile(dev):
    """hold with ffwd on and a profile loaded: ffwd 0 and u 0 (the PID's zero gains), not
    the first knot; openloop: no profile, the host's current alone. Mutations caught: the
    player's mode test dropped (the first knot in hold), the open-loop path adding the
    profile."""
    dev.load(PROFILE)
    dev.set("ffwd", "on")
    start_running(dev)
    frames = [f for f in dev.ticks(60) if f.raw["state"] == RUNNING]
    assert frames and {(f.raw["ffwd"], f.raw["u"]) for f in frames} == {(0, 0)}
    dev.set("mode", "openloop")
    dev.command("set_current", current=p.to_q16(0.25))
    dev.drain()
    frames = dev.ticks(20)
    assert {f.raw["ffwd"] for f in frames} == {0}
    assert {f.raw["u"] for f in frames} == {p.to_q16(0.25)}


def hold_run(d: Gated, ticks: int) -> list:
    """(u, ffwd) of the first running ticks of a hold 1 deg above the gate's angle, from
    a fresh start (arm, run), then disarmed."""
    d.command("hold", angle=p.to_q16(ANGLE + 1))
    start_running(d)
    frames = [f for f in d.ticks(ticks + 20) if f.raw["state"] == RUNNING]
    d.command("disarm")
    d.drain()
    assert len(frames) >= ticks
    return [(f.raw["u"], f.raw["ffwd"]) for f in frames[:ticks]]


@pytest.mark.parametrize("law", ["tdesmc", "pid"])
def test_a_hold_with_ffwd_on_is_the_hold_without_it_to_the_bit(dev, law):
    """The default law (and the default PID) holding 1 deg off the measured angle, so
    that u moves: with ffwd on and a profile of 0.5..1.5 A loaded, every tick's u is
    the same, bit for bit, as with ffwd off, and ffwd reads 0 in the hold. Mutation
    caught: ffwd_play_current without its mode test (the first knot, 0.5 A, added to u
    whenever reference_elapsed finds no timed reference)."""
    for name, value in (("law", law), ("pid_kp", 3.968), ("pid_ki", 0.15788),
                        ("pid_kd", 0.15948), ("slew_max", 0.02)):
        dev.set(name, value)
    dev.load(Profile.from_amps(np.linspace(0.5, 1.5, 20), 16))
    without = hold_run(dev, 300)
    dev.set("ffwd", "on")
    with_profile = hold_run(dev, 300)
    assert len({u for u, _ in without}) > 10  # the law acts
    assert with_profile == without
    assert {ffwd for _, ffwd in with_profile} == {0}


def test_the_output_limit_applies_to_the_profile(dev):
    """A profile of 2 A knots with i_max 0.5 A: u never exceeds i_max (the profile is
    inside the limit, not added after it), and equals it wherever the profile is above.
    Mutation caught: the app adding ffwd to the law's output after control_step."""
    dev.set("i_max", 0.5)
    strong = Profile(np.array([KNOT_MAX, KNOT_MAX // 8, KNOT_MAX, 0], dtype=np.int16), 32)
    dev.set("mode", "traj")
    dev.command("traj_append", to=p.to_q16(ANGLE + 1), ticks=200)
    dev.load(strong)
    dev.set("ffwd", "on")
    start = start_running(dev)
    frames = dev.ticks(strong.ticks + 20)
    check_plays(frames, strong, start, i_max=0.5)
    assert max(f.values["u"] for f in frames) == 0.5


def test_stop_fault_and_a_mode_change_stop_the_playback(dev):
    """Stopped or faulted nothing plays (ffwd 0 with u); a new run plays from the
    profile's start again, in step with the restarted trajectory; a change to hold plays
    none. Mutations caught: SIG_FFWD reporting the last value while stopped,
    the playback not restarting with reference_start (the run's second start), a hold
    after a trajectory playing the first knot."""
    dev.set("mode", "traj")
    dev.command("traj_append", to=p.to_q16(ANGLE + 1), ticks=100)
    dev.load(PROFILE)
    dev.set("ffwd", "on")
    start_running(dev)
    dev.ticks(50)
    dev.command("stop")
    stopped = dev.ticks(20)
    assert {(f.raw["ffwd"], f.raw["u"]) for f in stopped if f.raw["state"] != RUNNING} == {(0, 0)}
    start = dev.command("run")["tick"] + 1
    check_plays(dev.ticks(60), PROFILE, start)
    dev.set("mode", "hold")
    dev.drain()
    assert {f.raw["ffwd"] for f in dev.ticks(20)} == {0}
    dev.command("estop")
    dev.drain()
    faulted = dev.ticks(10)
    assert {(f.raw["ffwd"], f.raw["u"]) for f in faulted} == {(0, 0)}


SWITCHES = {  # while running: what restarts the law from the last tick's angle and current
    "mode": ("mode", "traj"),  # from stream before its first setpoint (the first knot)
    "law": ("law", "lsmc"),
    "rebuild": ("lambda1", 20.0),  # a gain: the staged laws taken over at a tick's start
}


@pytest.mark.parametrize("switch", list(SWITCHES))
def test_a_restart_of_the_law_under_the_profile_is_bumpless(dev, switch):
    """The TDE laws at rest under a constant 0.5 A profile (the angle on its setpoint, the
    current steady; mode stream before its first setpoint, which holds the angle): a
    mode change (stream to traj), a law switch and a rebuild each restart the law from the applied current
    with the profile's share kept out of the TDE, so u stays as it was to the bit. Mutations
    caught: control_start not handing the laws the last tick's profile current (u climbs
    by the slew limit for est_delay ticks: the profile counted twice), the period record
    not keeping it."""
    for name, value in (("law", "tdesmc"), ("hold_band", 0), ("slew_max", 0.02)):
        dev.set(name, value)
    dev.command("traj_append", to=p.to_q16(ANGLE), ticks=1000)
    knot = KNOT_SCALE // 2
    dev.load(Profile(np.array([knot, knot], dtype=np.int16), 16))
    dev.set("ffwd", "on")
    dev.set("mode", "stream")
    start_running(dev)
    steady = {f.raw["u"] for f in dev.ticks(100)[-20:]}
    assert len(steady) == 1 and steady != {0}
    (before,) = steady
    dev.set(*SWITCHES[switch])
    dev.drain()
    assert {f.raw["u"] for f in dev.ticks(60)} == {before}


def test_without_the_switch_nothing_plays(dev):
    """A loaded profile with ffwd off: ffwd and u stay 0 (the PID's zero gains). Mutation
    caught: ffwd_play_current not testing the parameter."""
    dev.set("mode", "traj")
    dev.command("traj_append", to=p.to_q16(ANGLE + 1), ticks=100)
    dev.load(PROFILE)
    start_running(dev)
    assert {(f.raw["ffwd"], f.raw["u"]) for f in dev.ticks(150)} == {(0, 0)}


def raises(name: str):
    return pytest.raises(p.DeviceError, match=name)


BAD_CHUNKS = {
    # case: (offset - count, knots, error, the mutation that lets it through)
    "gap": (1, [100], "bad_argument", "offset not checked against the count"),
    "repeat": (-1, [100], "bad_argument", "offset not checked against the count"),
    "above_2A": (0, [100, KNOT_MAX + 1], "out_of_range", "knots not checked above"),
    "below_minus_2A": (0, [-KNOT_MAX - 1, 100], "out_of_range", "knots not checked below"),
    "empty": (0, [], "bad_length", "an empty chunk accepted"),
    "too_long": (0, [1] * (CHUNK + 1), "bad_length", "FFWD_CHUNK not enforced"),
}


@pytest.mark.parametrize("case", list(BAD_CHUNKS))
def test_a_bad_chunk_is_refused_and_changes_nothing(dev, case):
    """Each refused chunk leaves the profile as it was: the next good chunk continues
    at the old count and the profile plays exactly the good knots. The mutations caught
    are named in BAD_CHUNKS."""
    shift, knots, error, _mutation = BAD_CHUNKS[case]
    good = PROFILE.knots.tolist()
    dev.command("ffwd_clear", knot_ticks=16, hold_ticks=0)
    assert dev.command("ffwd_append", offset=0, knots=good[:2])["count"] == 2
    with raises(error):
        dev.command("ffwd_append", offset=2 + shift, knots=knots)
    assert dev.command("ffwd_append", offset=2, knots=good[2:])["count"] == len(good)
    dev.set("ffwd", "on")
    dev.set("mode", "traj")
    dev.command("traj_append", to=p.to_q16(ANGLE + 1), ticks=100)
    start = start_running(dev)
    check_plays(dev.ticks(PROFILE.ticks + 10), PROFILE, start)


@pytest.mark.parametrize("knot_ticks, hold_ticks", [(8, 0), (17, 0), (64, 0), (0, 0),
                                                    (16, 3_600_001)])
def test_a_bad_clear_is_refused_and_keeps_the_profile(dev, knot_ticks, hold_ticks):
    """Knot spacings other than 16 and 32 ticks and a hold longer than an hour are
    refused; the loaded profile, its spacing and hold stay. Mutations caught: the
    spacing loop accepting any power of two (64), the hold not bounded."""
    dev.load(PROFILE, hold_ticks=5)
    with raises("bad_argument"):
        dev.command("ffwd_clear", knot_ticks=knot_ticks, hold_ticks=hold_ticks)
    assert dev.command("ffwd_append", offset=len(PROFILE.knots), knots=[PROFILE.knots[-1]])[
        "count"] == len(PROFILE.knots) + 1
    dev.set("ffwd", "on")
    dev.set("mode", "traj")
    dev.command("traj_append", to=p.to_q16(ANGLE + 1), ticks=100)
    start = start_running(dev) + 5
    check_plays(dev.ticks(PROFILE.ticks + 30), PROFILE, start)


def test_the_capacity_is_the_last_knot(dev):
    """ffwd_clear replies the capacity; it fills exactly, one more knot is queue_full and
    the count stays. Mutation caught: `>` as `>=` in the capacity test (the last chunk
    refused), or the test dropped (a knot past the array)."""
    capacity = dev.command("ffwd_clear", knot_ticks=32, hold_ticks=0)["capacity"]
    assert capacity == 4096
    count = 0
    while count < capacity:
        n = min(CHUNK, capacity - count)
        count = dev.command("ffwd_append", offset=count, knots=[count % 1000] * n)["count"]
    assert count == capacity
    with raises("queue_full"):
        dev.command("ffwd_append", offset=count, knots=[1])


def test_the_profile_cannot_change_while_it_plays(dev):
    """RUNNING with ffwd on, clear and append are not_while_running (the tick reads the
    knots); with ffwd off, or stopped, they are accepted. Mutation caught: playing()
    testing only the state, or only the switch."""
    dev.load(PROFILE)
    dev.set("ffwd", "on")
    assert dev.command("ffwd_append", offset=len(PROFILE.knots), knots=[1])["count"]
    start_running(dev)
    with raises("not_while_running"):
        dev.command("ffwd_clear", knot_ticks=16, hold_ticks=0)
    with raises("not_while_running"):
        dev.command("ffwd_append", offset=len(PROFILE.knots) + 1, knots=[1])
    dev.set("ffwd", "off")
    assert dev.command("ffwd_clear", knot_ticks=16, hold_ticks=0)["capacity"] == 4096


def test_an_odd_byte_is_a_bad_length(dev):
    """A knots tail of an odd number of bytes is refused by the generated thunk, a
    one-knot chunk is not. Mutations caught: the odd byte not checked (`& 0u`), the mask of
    i16[] tails taken as i32[]'s (`& 3u`, which refuses one knot)."""
    msg = p.COMMANDS["ffwd_append"]["id"]
    status, _, _ = dev.gate.run_while(dev.c.raw_command, msg, bytes([0, 0, 1, 0, 2]),
                                      "ffwd_append")
    assert p.ERRORS[status] == "bad_length"
    assert dev.command("ffwd_append", offset=0, knots=[1])["count"] == 1

