"""The smactl wire protocol's codec, built from the generated schema: framing, fields, checks.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

Everything protocol-specific (command ids, fields, parameters, signals, faults, CAN frames)
comes from smactl.wire._generated.schema, which firmware/tools/gen_protocol.py writes from
firmware/app/schema.toml. docs/protocol.md describes the format. Pure: no threads, no I/O;
smactl.link.client is the reliable client that speaks it.
"""

from __future__ import annotations

import binascii
import json
import struct
import zlib
from dataclasses import dataclass

from cobs import cobs

from smactl.wire._generated.schema import (
    DICTIONARY,  # noqa: F401  (re-exported: the handshake's)
    SCHEMA,
    SCHEMA_HASH,
)
from smactl.wire.fixedpoint import (
    Q8,
    Q16,
    to_q16,  # noqa: F401  (re-exported for encode_command callers)
)

PROTOCOL_VERSION = SCHEMA["protocol"]["version"]
FRAME_MAX = SCHEMA["protocol"]["max_frame"]
FIELD_FMT = {"u8": "B", "u16": "H", "u32": "I", "i32": "i", "q16": "i", "q8": "i"}
ARRAY_FMT = {"i32[]": "i", "i16[]": "h"}  # a field that takes the rest of the frame
FIELD_SCALE = {"q16": Q16, "q8": Q8}
PARAM_TYPES = [t["name"] for t in SCHEMA["param_type"]]  # in the order of the wire's type tags
PARAM_SCALE = {t["name"]: 1 << t["frac_bits"] for t in SCHEMA["param_type"]}

STATES = [s["name"] for s in SCHEMA["state"]]
ERRORS = [e["name"] for e in SCHEMA["error"]]
ERROR_DOCS = [e["doc"] for e in SCHEMA["error"]]
FAULTS = [f["name"] for f in SCHEMA["fault"]]
SIGNALS = [s["name"] for s in SCHEMA["signal"]]
SIGNAL_TYPES = {s["name"]: s["type"] for s in SCHEMA["signal"]}
COMMANDS = {c["name"]: c for c in SCHEMA["command"]}
MESSAGES = {m["id"]: m for m in SCHEMA["message"]}
CAN_FRAMES = {c["name"]: c for c in SCHEMA["can"]}
CAN_FRAMES_BY_CMD = {c["cmd"]: c for c in SCHEMA["can"]}
# The wire values of traj_preset's speed (the paper's Fig. 5).
PAPER_PRESETS = {name: i for i, name in enumerate(COMMANDS["traj_preset"]["values"]["speed"])}
HW_CAUSES = [c["name"] for c in SCHEMA["hw_cause"]]
CAN_CMD_BITS = SCHEMA["protocol"]["can_cmd_bits"]
MSG_ACK = next(m["id"] for m in SCHEMA["message"] if m["name"] == "ack")
MSG_TELEMETRY = next(m["id"] for m in SCHEMA["message"] if m["name"] == "telemetry")


class FrameError(ValueError):
    """A byte-stream frame failed COBS, length or CRC checks."""


class DeviceError(RuntimeError):
    """The device answered a command with an error status."""

    def __init__(self, command: str, code: int):
        self.command, self.code = command, code
        known = code < len(ERRORS)
        name = ERRORS[code] if known else f"error {code}"
        doc = ERROR_DOCS[code] if known else "unknown error code"
        self.name = name
        super().__init__(f"{command}: {name} ({doc})")


class MismatchError(RuntimeError):
    """The device speaks a different protocol or schema; the host refuses to command it."""


# ---------------------------------------------------------------------------------------
# Framing: seq:u8 msg:u8 payload crc16:be, COBS, 0x00.

def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF)."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_frame(seq: int, msg: int, payload: bytes = b"") -> bytes:
    raw = bytes([seq & 0xFF, msg]) + payload
    if len(raw) + 2 > FRAME_MAX:
        raise ValueError(f"frame of {len(raw) + 2} bytes exceeds {FRAME_MAX}")
    return cobs.encode(raw + struct.pack(">H", crc16(raw))) + b"\x00"


def decode_frame(encoded: bytes) -> tuple[int, int, bytes]:
    """Decode one frame without its delimiter into (seq, msg, payload)."""
    try:
        raw = cobs.decode(encoded)
    except cobs.DecodeError as e:
        raise FrameError(f"bad COBS: {e}") from None
    if not 4 <= len(raw) <= FRAME_MAX:
        raise FrameError(f"bad length {len(raw)}")
    if crc16(raw[:-2]) != struct.unpack(">H", raw[-2:])[0]:
        raise FrameError("bad CRC")
    return raw[0], raw[1], raw[2:-2]


class FrameReader:
    """Split a byte stream at 0x00 and decode the frames; bad frames are counted."""

    def __init__(self):
        self._buf = bytearray()
        self.errors = 0

    def feed(self, data: bytes) -> list[tuple[int, int, bytes]]:
        self._buf += data
        frames = []
        while (end := self._buf.find(0)) >= 0:
            chunk, self._buf = bytes(self._buf[:end]), self._buf[end + 1:]
            if not chunk:
                continue
            try:
                frames.append(decode_frame(chunk))
            except FrameError:
                self.errors += 1
        return frames


# ---------------------------------------------------------------------------------------
# Field codecs.

def pack_fields(fields: list, values: dict) -> bytes:
    out = b""
    for name, kind in fields:
        v = values[name]
        if kind == "bytes":
            out += bytes(v)
        elif kind in ARRAY_FMT:
            out += struct.pack(f"<{len(v)}{ARRAY_FMT[kind]}", *v)
        else:
            out += struct.pack("<" + FIELD_FMT[kind], v)
    return out


def unpack_fields(fields: list, data: bytes) -> dict:
    out, off = {}, 0
    for name, kind in fields:
        if kind == "bytes":
            out[name], off = data[off:], len(data)
        elif kind in ARRAY_FMT:
            n = (len(data) - off) // struct.calcsize(ARRAY_FMT[kind])
            out[name], off = (list(struct.unpack_from(f"<{n}{ARRAY_FMT[kind]}", data, off)),
                              len(data))
        else:
            fmt = "<" + FIELD_FMT[kind]
            if off + struct.calcsize(fmt) > len(data):
                raise FrameError(f"{len(data)} bytes: field {name} missing")
            (out[name],) = struct.unpack_from(fmt, data, off)
            off += struct.calcsize(fmt)
    if off != len(data):
        raise FrameError(f"{len(data) - off} trailing bytes")
    return out


def encode_command(name: str, **args) -> tuple[int, bytes]:
    """Command id and payload; q16/q8 fields take raw integers (use to_q16)."""
    cmd = COMMANDS[name]
    return cmd["id"], pack_fields(cmd["args"], args)


# ---------------------------------------------------------------------------------------
# Parameters.

@dataclass(frozen=True)
class Param:
    name: str
    id: int
    type: str
    unit: str
    runtime: bool
    min: float
    max: float
    default: float | str
    values: tuple = ()
    doc: str = ""

    @property
    def type_tag(self) -> int:
        return PARAM_TYPES.index(self.type)

    @property
    def held_default(self):
        """The default as the device holds it: 19.3 deg/s in Q16.16 reads back 19.300003."""
        return self.from_raw(self.to_raw(self.default))

    def to_raw(self, value) -> int:
        if self.type == "enum":
            return self.values.index(value) if isinstance(value, str) else int(value)
        return max(-(1 << 31), min((1 << 31) - 1, round(value * PARAM_SCALE[self.type])))

    def set_args(self, value) -> dict:
        """The param_set arguments that write value."""
        return {"id": self.id, "type": self.type_tag, "value": self.to_raw(value)}

    def from_raw(self, raw: int):
        if self.type == "enum":
            return self.values[raw] if 0 <= raw < len(self.values) else raw
        if self.type in ("u8", "i32"):
            return raw
        return raw / PARAM_SCALE[self.type]


def params_from_schema(schema: dict) -> dict[str, Param]:
    out = {}
    for p in schema["param"]:
        enum = p["type"] == "enum"
        out[p["name"]] = Param(p["name"], p["id"], p["type"], p["unit"], p["runtime"],
                               0 if enum else p["min"],
                               len(p["values"]) - 1 if enum else p["max"],
                               p["default"], tuple(p.get("values", ())), p["doc"])
    return out


PARAMS = params_from_schema(SCHEMA)


def signal_mask(names) -> int:
    return sum(1 << SIGNALS.index(n) for n in names)


def fault_names(word: int) -> list[str]:
    return [name for i, name in enumerate(FAULTS) if word >> i & 1]


RULES = SCHEMA["rule"]


def rule_params(rule: dict) -> list[str]:
    return rule["less"] if "less" in rule else [rule["nonzero"]]


def rule_text(rule: dict) -> str:
    """The rule as docs/parameters.md states it."""
    if "less" in rule:
        return f"{rule['less'][0]} < {rule['less'][1]}"
    return f"{rule['nonzero']} != 0"


def broken_rules(values: dict) -> list[dict]:
    """The schema's rules between parameters that values (name: engineering value) break,
    compared as the device does, on the raw values; rules naming a parameter not in values
    are skipped."""
    broken = []
    for rule in RULES:
        names = rule_params(rule)
        if not all(n in values for n in names):
            continue
        raw = [PARAMS[n].to_raw(values[n]) for n in names]
        if (raw[0] >= raw[1]) if "less" in rule else raw[0] == 0:
            broken.append(rule)
    return broken


def hw_cause_names(word: int) -> list[str]:
    """The causes behind a hardware fault, from the board reply's hw_cause."""
    return [name for i, name in enumerate(HW_CAUSES) if word >> i & 1]


@dataclass
class Telemetry:
    seq: int
    tick: int
    dropped: int
    values: dict  # signal name -> engineering value (q16 as float)
    raw: dict     # signal name -> raw int


def decode_telemetry(payload: bytes) -> Telemetry:
    f = unpack_fields(MESSAGES[MSG_TELEMETRY]["fields"], payload)
    names = [n for i, n in enumerate(SIGNALS) if f["mask"] >> i & 1]
    if len(names) != len(f["values"]):
        raise FrameError("telemetry mask does not match the values")
    raw = dict(zip(names, f["values"], strict=True))
    values = {n: v / FIELD_SCALE[SIGNAL_TYPES[n]] if SIGNAL_TYPES[n] in FIELD_SCALE else v
              for n, v in raw.items()}
    return Telemetry(f["seq"], f["tick"], f["dropped"], values, raw)


# ---------------------------------------------------------------------------------------
# Handshake check.

def schema_diff(device: dict, host: dict) -> list[str]:
    """Human-readable differences between two schema dictionaries."""
    out = []
    for key, label in (("param", "parameter"), ("command", "command"), ("signal", "signal"),
                       ("fault", "fault"), ("can", "CAN frame")):
        d = {x["name"]: x for x in device.get(key, [])}
        h = {x["name"]: x for x in host.get(key, [])}
        out += [f"{label} {n!r} only on the device" for n in sorted(d.keys() - h.keys())]
        out += [f"{label} {n!r} only on the host" for n in sorted(h.keys() - d.keys())]
        for n in sorted(d.keys() & h.keys()):
            if d[n] != h[n]:
                fields = sorted(k for k in d[n].keys() | h[n].keys()
                                if d[n].get(k) != h[n].get(k))
                out.append(f"{label} {n!r} differs in {', '.join(fields)}")
    return out


def format_version(fw: int) -> str:
    """The firmware's version word (major << 16 | minor << 8 | patch) as text."""
    return f"{fw >> 16}.{fw >> 8 & 0xFF}.{fw & 0xFF}"


def check_identity(info: dict, dictionary: bytes) -> dict:
    """Raise MismatchError naming every difference; return the device's schema."""
    problems = []
    if info["protocol_version"] != PROTOCOL_VERSION:
        problems.append(f"protocol version {info['protocol_version']} on the device, "
                        f"{PROTOCOL_VERSION} on the host")
    if zlib.crc32(dictionary) != info["schema_hash"]:
        problems.append("dictionary download corrupt (CRC-32 does not match the hash)")
        raise MismatchError("; ".join(problems))
    try:
        device = json.loads(dictionary)
    except (ValueError, UnicodeDecodeError) as exc:
        raise MismatchError(f"the device's dictionary is not JSON ({exc})") from None
    if not isinstance(device, dict):
        raise MismatchError("the device's dictionary is not a JSON object")
    if info["schema_hash"] != SCHEMA_HASH:
        fw = info["firmware_version"]
        problems.append(f"schema hash 0x{info['schema_hash']:08x} on the device "
                        f"(firmware {format_version(fw)}), "
                        f"0x{SCHEMA_HASH:08x} on the host")
        problems += schema_diff(device, SCHEMA)
    if problems:
        raise MismatchError("refusing to command the device: " + "; ".join(problems))
    return device


# ---------------------------------------------------------------------------------------
# CAN frames: 11-bit id = node_id << CAN_CMD_BITS | cmd, 8 data bytes.

def can_id(node: int, name: str) -> int:
    return node << CAN_CMD_BITS | CAN_FRAMES[name]["cmd"]


def can_node_of(arbitration_id: int) -> int:
    return arbitration_id >> CAN_CMD_BITS


def can_cmd_of(arbitration_id: int) -> int:
    return arbitration_id & ((1 << CAN_CMD_BITS) - 1)


def encode_can(name: str, **fields) -> bytes:
    return pack_fields(CAN_FRAMES[name]["fields"], fields).ljust(8, b"\x00")


def decode_can(arbitration_id: int, data: bytes) -> tuple[int, str, dict]:
    """(node, frame name, fields) of a received frame."""
    frame = CAN_FRAMES_BY_CMD.get(can_cmd_of(arbitration_id))
    if frame is None or len(data) != 8:
        raise FrameError(f"unknown CAN frame 0x{arbitration_id:03x}")
    size = sum(struct.calcsize(FIELD_FMT[t]) for _, t in frame["fields"])
    return can_node_of(arbitration_id), frame["name"], unpack_fields(frame["fields"], data[:size])

