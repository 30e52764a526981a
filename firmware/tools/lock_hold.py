"""Longest interrupt-lock hold of the poll on the STM32F405 image, counted in Unicorn (make size).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

The poll (host commands, CAN frames, a fault it sees) masks the tick with hal_irq_save
where it changes what the tick uses; a tick that falls due meanwhile starts late by the
rest of that hold. This loads build/stm32f4/smactl.elf as bench_tick.py does, starts the
app, and sends every serial command and CAN frame in the states where they act, every
parameter write (disarmed, and running for the runtime ones), the mode and law switches
while running and a CAN bus-off, with the laws at their costliest (est_delay 15,
prefilter_order 4), ticks in between. Each goes through app_receive or app_poll; the
instructions from an outermost hal_irq_save to the hal_irq_restore that unmasks are
counted, callees included. Usage: lock_hold.py [--out build/lock.json]
"""

import argparse
import json
import pathlib
import sys

from bench_tick import CAN_TME_ALL, CAN_TSR, ELF, USART1_SR, USART_TXE, finish_dma, put32, read32
from callgraph import read_instructions
from size import Target, model_cycles

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host"))
from smactl.wire import codec as p

REGIONS = [(0x08000000, 1 << 20), (0x20000000, 128 << 10), (0x40000000, 512 << 10),
           (0x00000000, 1 << 16)]
RETURN_ADDRESS = 0x0000fff0
GOAL_LOCK_HOLD_INSTRUCTIONS = 2000
CAN_RF0R, CAN_ESR, CAN_RI0R, CAN_RDT0R, CAN_RDL0R = (0x4000640C, 0x40006418, 0x400065B0,
                                                     0x400065B4, 0x400065B8)
CAN_ID_SHIFT, CAN_ESR_BOFF = 21, 1 << 2
TICKS_BETWEEN = 3


class Poll:
    """The board image with the app started; runs poll work and records its lock holds."""

    def __init__(self, elf: str):
        self.t = Target(elf, regions=REGIONS, return_address=RETURN_ADDRESS)
        self.instructions = read_instructions("arm-none-eabi-objdump", elf)
        t = self.t
        put32(t, USART1_SR, USART_TXE)
        put32(t, CAN_TSR, CAN_TME_ALL)
        # 16 x 2321 >> 2 = code 9284: 20 deg at the default scaling, inside the stroke.
        t.uc.mem_write(t.address["samples"], (2321).to_bytes(2, "little") * 16)
        t.call("app_init")
        put32(t, t.address["can_ready"], 1)
        self.scratch = t.address["__bss_end__"] + 64
        self.save = t.address["hal_irq_save"] & ~1
        self.restore = t.address["hal_irq_restore"] & ~1
        self.seq = 0
        self.holds: list[tuple[int, int, str, dict]] = []  # instructions, cycles, what, by function

    def _record(self, what: str, trace: list) -> None:
        depth, start = 0, 0
        for i, (address, _size) in enumerate(trace):
            if address == self.save:
                depth += 1
                start = i if depth == 1 else start
            elif address == self.restore:
                depth -= 1
                if depth == 0:  # the restore's first instruction unmasks
                    held = trace[start:i + 1]
                    by_function: dict[str, int] = {}
                    for a, _ in held:
                        name = self.t.function_at(a)
                        by_function[name] = by_function.get(name, 0) + 1
                    self.holds.append((len(held), model_cycles(held, self.instructions), what,
                                       by_function))
        if depth != 0:
            sys.exit(f"{what}: the lock is still held at the end of the poll")

    def ticks(self, n: int = TICKS_BETWEEN) -> None:
        for _ in range(n):
            self.t.call("systick_handler")
            finish_dma(self.t, bytearray())

    def command(self, name: str, after: int = TICKS_BETWEEN, **args) -> dict:
        """One command, which the device must accept (a refused one would not measure it),
        then after ticks."""
        self.seq = (self.seq + 1) & 0xff
        msg, payload = p.encode_command(name, **args)
        frame = p.encode_frame(self.seq, msg, payload)
        self.t.uc.mem_write(self.scratch, frame)
        finish_dma(self.t, bytearray())
        trace: list = []
        self.t.call("app_receive", self.scratch, len(frame), trace=trace)
        self._record(name, trace)
        wire = bytearray()
        finish_dma(self.t, wire)
        acks = [f for f in wire.split(b"\x00")[:-1] if p.decode_frame(f)[:2] == (self.seq, p.MSG_ACK)]
        ack = p.unpack_fields(p.MESSAGES[p.MSG_ACK]["fields"], p.decode_frame(acks[-1])[2]) \
            if acks else {"status": None}
        if ack["status"] != 0:
            sys.exit(f"{name} {args}: refused ({ack['status']})")
        self.ticks(after)
        return p.unpack_fields(p.COMMANDS[name]["reply"], ack["reply"])

    def nudge(self, q: p.Param) -> None:
        """Write q one raw step (an enum: one value) away from its value, then back."""
        raw = self.command("param_get", id=q.id)["value"]
        if q.type == "enum":
            near = 1 - min(raw, 1)
        else:
            near = raw + 1 if raw < q.to_raw(q.max) else raw - 1
        for value in (near, raw):
            self.command("param_set", id=q.id, type=q.type_tag, value=value)

    def set(self, name: str, value, after: int = TICKS_BETWEEN) -> None:
        self.command("param_set", after=after, **p.PARAMS[name].set_args(value))

    def can(self, name: str, **fields) -> None:
        t = self.t
        data = p.encode_can(name, **fields)
        node = p.PARAMS["can_node_id"].default
        put32(t, CAN_RI0R, p.can_id(node, name) << CAN_ID_SHIFT)
        put32(t, CAN_RDT0R, 8)
        t.uc.mem_write(CAN_RDL0R, data)
        put32(t, CAN_RF0R, 1)  # one frame pending; releasing it clears the count
        self.poll(f"CAN {name}")

    def poll(self, what: str) -> None:
        trace: list = []
        self.t.call("app_poll", trace=trace)
        self._record(what, trace)
        self.ticks()


def exercise(poll: Poll) -> None:
    """Every command, CAN frame and parameter write, in the states where each acts."""
    c, s = poll.command, poll.set
    for name, value in [("link_timeout_ms", 60000), ("i2t_limit", p.PARAMS["i2t_limit"].max),
                        ("telem_signals", (1 << len(p.SIGNALS)) - 1), ("telem_decimation", 1),
                        ("can_heartbeat_ms", 1), ("can_telem_ms", 1), ("est_delay", 15),
                        ("prefilter_order", 4)]:
        s(name, value)
    for q in p.PARAMS.values():  # each a step off and back, disarmed
        poll.nudge(q)
    c("identify", offset=0)
    for name in ("heartbeat", "board", "stats", "param_save", "param_load"):
        c(name)
    c("loop_jitter", reset=0)
    c("hold", angle=p.to_q16(22))
    for speed in p.PAPER_PRESETS.values():
        c("traj_preset", speed=speed)
    c("traj_clear")
    for k in range(p.SCHEMA["protocol"]["traj_queue"]):
        c("traj_append", to=p.to_q16(21 + k % 2), ticks=500 + k)
    c("traj_start")
    c("ffwd_clear", knot_ticks=16, hold_ticks=0)
    c("ffwd_append", offset=0, knots=[4096] * p.SCHEMA["protocol"]["ffwd_chunk"])
    c("set_current", current=p.to_q16(0.5))
    s("lambda1", 20, after=0)  # staged, and no tick between: run takes the staged laws over
    c("arm", after=0)
    c("run")
    s("lambda1", 21, after=0)
    c("restart")
    for q in p.PARAMS.values():  # the runtime ones while running
        if q.runtime and q.type != "enum":
            poll.nudge(q)
    for law in ("pid", "lsmc", "tdesmc"):
        s("law", law)
    for mode in ("traj", "stream", "openloop", "hold"):
        s("mode", mode)
    s("mode", "stream")
    tick = int.from_bytes(poll.t.uc.mem_read(poll.t.address["now"], 4), "little")
    chunk = [p.to_q16(20 + k / 100) for k in range(p.SCHEMA["protocol"]["stream_max"])]
    c("stream", start_tick=tick + 20, angles=chunk)
    c("stream", start_tick=tick + 20 + len(chunk), angles=chunk)
    c("set_current", current=p.to_q16(0.5))
    c("loop_jitter", reset=1)
    c("stop")
    c("run")
    c("estop")
    c("clear_faults")
    c("disarm")
    c("param_defaults")
    for name, value in [("link_timeout_ms", 60000), ("est_delay", 15), ("prefilter_order", 4),
                        ("can_heartbeat_ms", 1)]:
        s(name, value)
    actions = p.CAN_FRAMES["set_state"]["values"]["action"]
    poll.can("set_state", action=actions.index("arm"))
    poll.can("set_state", action=actions.index("run"))
    poll.can("setpoint", angle=p.to_q16(25))
    poll.can("param_read", id=p.PARAMS["lambda1"].id)
    lam, mode = p.PARAMS["lambda1"], p.PARAMS["mode"]
    poll.can("param_write", id=lam.id, type=lam.type_tag, reserved=0, value=lam.to_raw(20))
    poll.can("param_write", id=mode.id, type=mode.type_tag, reserved=0,
             value=mode.to_raw("traj"))
    poll.can("set_state", action=actions.index("stop"))
    poll.can("estop")
    poll.can("set_state", action=actions.index("clear_faults"))
    put32(poll.t, CAN_ESR, CAN_ESR_BOFF)
    poll.poll("CAN bus-off seen by the poll")


def measure(elf: str) -> dict:
    poll = Poll(elf)
    exercise(poll)
    if read32(poll.t, CAN_ESR) != CAN_ESR_BOFF or poll.t.call("state_get") != \
            p.STATES.index("fault"):
        sys.exit("the bus-off did not latch the hardware fault: the run is not what it says")
    worst = max(poll.holds, key=lambda h: h[0])
    per_source: dict[str, int] = {}
    for n, _, what, _ in poll.holds:
        per_source[what] = max(per_source.get(what, 0), n)
    return {
        "lock_hold_instructions_worst": worst[0],
        "lock_hold_cycles_model_worst": worst[1],
        "lock_hold_worst_source": worst[2],
        "lock_hold_worst_by_function": dict(sorted(worst[3].items(), key=lambda kv: -kv[1])[:8]),
        "lock_holds_counted": len(poll.holds),
        "lock_hold_instructions_by_source": dict(sorted(per_source.items(),
                                                         key=lambda kv: -kv[1])),
        "goal": {"limit": GOAL_LOCK_HOLD_INSTRUCTIONS, "worst": worst[0],
                 "met": worst[0] < GOAL_LOCK_HOLD_INSTRUCTIONS},
    }


def print_summary(r: dict) -> None:
    print(f"interrupt lock held by the poll (smactl.elf): longest {r['lock_hold_instructions_worst']}"
          f" instructions (~{r['lock_hold_cycles_model_worst']} model cycles), in "
          f"{r['lock_hold_worst_source']}; {r['lock_holds_counted']} holds counted")
    top = ", ".join(f"{k} {v}" for k, v in list(r["lock_hold_instructions_by_source"].items())[:5])
    print(f"  longest by source: {top}")
    g = r["goal"]
    print(f"goal lock_hold_instructions: {g['worst']} < {g['limit']}: "
          f"{'met' if g['met'] else 'MISSED'}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "build" / "lock.json"))
    args = parser.parse_args()
    result = measure(str(ELF))
    pathlib.Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print_summary(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
