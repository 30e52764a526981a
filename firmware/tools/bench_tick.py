"""Cost of the full 1 kHz tick on the STM32F405 image, counted in Unicorn (a benchmark).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Loads build/stm32f4/smactl.elf as a Cortex-M4 with its peripherals as plain memory (the
CAN mailboxes empty, the ADC's DMA ring at 20 deg), starts the app, configures the worst
case over the real command path (COBS frames into app_receive: all signals every
tick, CAN heartbeat and telemetry every tick, the paper's high-speed trajectory with the
default TDE-HTSMC and a feed-forward profile playing, between knots on every tick but one
in 16) and counts the instructions of each systick_handler (app_tick) call.
The UART's transmit DMA (stream 7) is played by the bench: after each tick it takes the
run the firmware started, clears EN as the hardware does at the end of the transfer, and
calls dma2_stream7_handler, whose instructions count as work the tick causes. The bytes
taken must decode (host protocol) into one telemetry frame per tick, none dropped.
The CPU's work per millisecond is the tick, that interrupt, and the entry and exit of
both. Also: the tick with the receive ring full of garbage, the receive interrupt's cost
per byte, the image's sections and the worst-case stack from -fstack-usage plus the
exception frames.
Usage: bench_tick.py [--out build/tick.json]
"""

import argparse
import json
import pathlib
import subprocess
import sys

from callgraph import read_instructions, read_program
from size import Target, model_cycles, read_stack_frames, worst_stack

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "host"))
from smactl.wire import codec as p

ELF = ROOT / "build" / "stm32f4" / "smactl.elf"
OBJECTS = ROOT / "build" / "stm32f4" / "board"
REGIONS = [(0x08000000, 1 << 20), (0x20000000, 128 << 10), (0x40000000, 512 << 10),
           (0x00000000, 1 << 16)]
RETURN_ADDRESS = 0x0000fff0  # unmapped by the image: a call ends when it returns here
USART1_SR, USART_TXE, USART_RXNE = 0x40011000, 0x80, 0x20
DMA2_S7CR, DMA2_S7NDTR, DMA2_S7M0AR, DMA_EN = 0x400264B8, 0x400264BC, 0x400264C4, 1
CAN_TSR, CAN_TME_ALL = 0x40006408, 7 << 26
TICKS = 300  # the start of the trajectory: the tick's cost barely varies (see median)
# Knots 16 ticks apart, no two alike, over the measured ticks and past them (1/8192 A).
FFWD_KNOTS = [(k % 7) * 300 - 900 for k in range(2 * TICKS // 16)]
EXCEPTION_FRAME = 32  # eight words, no FPU context (soft-float image)
# Cortex-M4 interrupt entry (12 cycles, stacking and vector fetch) and exit (taken as the
# same): not part of a traced call, added per interrupt to the work per millisecond.
EXCEPTION_ENTRY_EXIT_CYCLES = 24


def put32(t: Target, address: int, value: int) -> None:
    t.uc.mem_write(address, (value & 0xffffffff).to_bytes(4, "little"))


def command(t: Target, scratch: int, seq: int, name: str, **args) -> None:
    msg, payload = p.encode_command(name, **args)
    frame = p.encode_frame(seq, msg, payload)
    t.uc.mem_write(scratch, frame)
    t.call("app_receive", scratch, len(frame))


def set_param(t: Target, scratch: int, seq: int, name: str, value) -> None:
    command(t, scratch, seq, "param_set", **p.PARAMS[name].set_args(value))


def read32(t: Target, address: int) -> int:
    return int.from_bytes(t.uc.mem_read(address, 4), "little")


def finish_dma(t: Target, wire: bytearray) -> list:
    """Play the transmit DMA: each run the firmware started goes to wire, then EN clears
    and the transfer-complete interrupt runs (it may start the next run). Returns the
    interrupts' traces."""
    traces = []
    while read32(t, DMA2_S7CR) & DMA_EN:
        wire += t.uc.mem_read(read32(t, DMA2_S7M0AR), read32(t, DMA2_S7NDTR))
        put32(t, DMA2_S7CR, read32(t, DMA2_S7CR) & ~DMA_EN)
        trace: list = []
        t.call("dma2_stream7_handler", trace=trace)
        traces.append(trace)
    return traces


def tick_cost(t: Target, instructions: dict, wire: bytearray) -> tuple[int, int, dict, int, int]:
    """The tick's instructions, model cycles and instructions per function, then the
    DMA interrupts it causes: their instructions and cycles, entries and exits included."""
    trace: list = []
    t.call("systick_handler", trace=trace)
    by_function: dict[str, int] = {}
    for address, _ in trace:
        name = t.function_at(address)
        by_function[name] = by_function.get(name, 0) + 1
    dma = finish_dma(t, wire)
    dma_cycles = sum(model_cycles(d, instructions) + EXCEPTION_ENTRY_EXIT_CYCLES for d in dma)
    return (len(trace), model_cycles(trace, instructions), by_function,
            sum(len(d) for d in dma), dma_cycles)


def running_target() -> Target:
    """The board image after app_init and the worst-case set-up, RUNNING."""
    t = Target(str(ELF), regions=REGIONS, return_address=RETURN_ADDRESS)
    put32(t, USART1_SR, USART_TXE)
    put32(t, CAN_TSR, CAN_TME_ALL)
    # 16 x 2321 >> 2 = code 9284: 20 deg at the default scaling, inside the stroke.
    t.uc.mem_write(t.address["samples"], (2321).to_bytes(2, "little") * 16)
    t.call("app_init")
    put32(t, t.address["can_ready"], 1)
    scratch = t.address["__bss_end__"] + 64
    seq = 0
    for name, value in [("telem_signals", (1 << len(p.SIGNALS)) - 1), ("telem_decimation", 1),
                        ("can_heartbeat_ms", 1), ("can_telem_ms", 1), ("link_timeout_ms", 0),
                        # No plant moves the angle: the law saturates, and must not trip.
                        ("i2t_limit", p.PARAMS["i2t_limit"].max), ("mode", "traj"),
                        ("ffwd", "on")]:
        seq += 1
        set_param(t, scratch, seq, name, value)
    for name, args_ in [("ffwd_clear", {"knot_ticks": 16, "hold_ticks": 0}),
                        ("ffwd_append", {"offset": 0, "knots": FFWD_KNOTS}),
                        ("traj_preset", {"speed": 2}), ("arm", {}), ("run", {})]:
        seq += 1
        command(t, scratch, seq, name, **args_)
    finish_dma(t, bytearray())  # the acks
    return t


def telemetry_frames(wire: bytes) -> list[p.Telemetry]:
    """The telemetry frames on the wire, each checked by the host's decoder."""
    frames = wire.split(b"\x00")
    if frames[-1]:
        sys.exit("the last frame on the wire has no delimiter")
    out = []
    for f in frames[:-1]:
        _seq, msg, payload = p.decode_frame(f)
        if msg == p.MSG_TELEMETRY:
            out.append(p.decode_telemetry(payload))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "build" / "tick.json"))
    args = parser.parse_args()
    t = running_target()
    instructions = read_instructions("arm-none-eabi-objdump", str(ELF))
    wire = bytearray()
    costs = [tick_cost(t, instructions, wire) for _ in range(TICKS)]
    state, fault = t.call("state_get"), t.call("state_faults") & 0xffffffff
    if state != p.STATES.index("running"):
        sys.exit(f"the device left RUNNING ({', '.join(p.fault_names(fault))}); "
                 "the bench is not the worst case")
    telemetry = telemetry_frames(bytes(wire))
    if (len(telemetry) != TICKS or any(len(f.values) != len(p.SIGNALS) for f in telemetry)
            or any(f.dropped or f.seq != telemetry[0].seq + i for i, f in enumerate(telemetry))):
        sys.exit(f"{len(telemetry)} full telemetry frames for {TICKS} ticks: "
                 "the bench is not the worst case")
    per_ms = [c[1] + EXCEPTION_ENTRY_EXIT_CYCLES + c[4] for c in costs]
    worst = max(range(TICKS), key=lambda i: per_ms[i])
    # A host flooding the UART: the receive ring full of garbage when the tick runs.
    t.uc.mem_write(t.address["rx"], b"\x55" * 512)
    t.uc.mem_write(t.address["rx_head"], (512).to_bytes(2, "little"))
    flooded = max(tick_cost(t, instructions, bytearray())[0] for _ in range(200))
    t.uc.mem_write(t.address["rx_head"], (0).to_bytes(2, "little"))
    t.uc.mem_write(t.address["rx_tail"], (0).to_bytes(2, "little"))
    put32(t, USART1_SR, USART_TXE | USART_RXNE)
    trace: list = []
    t.call("usart1_handler", trace=trace)
    rx_byte = len(trace)

    program = read_program("arm-none-eabi-objdump", sorted(str(o) for o in OBJECTS.rglob("*.o")))
    frames = read_stack_frames(OBJECTS)
    # The DMA interrupt has the tick's priority: one of the two at a time.
    tick_stack = max(worst_stack(program, frames, "systick_handler"),
                     worst_stack(program, frames, "dma2_stream7_handler"))
    uart_stack = worst_stack(program, frames, "usart1_handler")
    poll_stack = worst_stack(program, frames, "main")
    size = subprocess.run(["arm-none-eabi-size", str(ELF)], capture_output=True, text=True,
                          check=True).stdout.splitlines()[1].split()
    result = {
        "tick_instructions_worst": costs[worst][0],
        "tick_cycles_model_worst": costs[worst][1],
        "tick_instructions_median": sorted(c[0] for c in costs)[TICKS // 2],
        "tick_instructions_by_function": dict(sorted(costs[worst][2].items(),
                                                     key=lambda kv: -kv[1])[:12]),
        "tx_dma_interrupt_instructions": costs[worst][3],
        "tx_dma_interrupt_cycles_model": costs[worst][4],
        "interrupt_entry_exit_cycles_model": EXCEPTION_ENTRY_EXIT_CYCLES,
        "cpu_cycles_per_ms_worst": per_ms[worst],
        "cpu_share_at_168_mhz": per_ms[worst] / 168000,
        "telemetry_frame_bytes_on_wire": len(wire) // TICKS,
        "tick_instructions_worst_rx_ring_full": flooded,
        "usart_rx_instructions_per_byte": rx_byte,
        "text": int(size[0]), "data": int(size[1]), "bss": int(size[2]),
        # Main loop, preempted by the tick, preempted by the UART: each adds its frame.
        "stack_worst_bytes": poll_stack + tick_stack + uart_stack + 2 * EXCEPTION_FRAME,
        "stack_parts": {"main": poll_stack, "tick": tick_stack, "uart": uart_stack,
                        "exception_frames": 2 * EXCEPTION_FRAME},
    }
    pathlib.Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
