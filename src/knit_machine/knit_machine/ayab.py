"""AYAB serial protocol (API v6) codec: SLIP framing, CRC-8, every message's fields. Pure (no ROS, no serial).

From the protocol as the AYAB firmware implements it (``ayab-firmware`` ``src/ayab/com.h``, ``com.cpp``,
``encoders.h``, ``fsm.h``): 115200 baud; each message is a SLIP frame (RFC 1055: END 0xC0, ESC 0xDB, ESC_END 0xDC,
ESC_ESC 0xDD) whose first byte is the message id. Host -> firmware messages that change state end in a CRC-8
(Dallas/Maxim, reflected polynomial 0x8C, initial value 0) of every byte before it.

    id    name       dir       fields (bytes)
    0x03  reqInfo    host->fw  -
    0xC3  cnfInfo    fw->host  api, major, minor, patch, suffix (16 chars, NUL padded) + NUL   (22 bytes)
    0x05  reqInit    host->fw  machine (KH910=0, KH930=1, KH270=2), crc
    0xC5  cnfInit    fw->host  error
    0x01  reqStart   host->fw  start needle, stop needle, flags (bit0 continuous reporting, bit1 beeper), crc
    0xC1  cnfStart   fw->host  error
    0x82  reqLine    fw->host  line number (mod 256), error
    0x42  cnfLine    host->fw  line number, color, flags (bit0 last line), bitmap (25 bytes; 14 on KH270), crc
    0x84  indState   fw->host  error, state, hall left (u16 BE), hall right (u16 BE), carriage, position, direction
    0x04  reqTest    host->fw  machine
    0xC4  cnfTest    fw->host  error
    0x25..0x2F       host->fw  test commands (help, send, beep, setSingle(solenoid, value), setAll(u16 BE),
                               readEOLsensors, readEncoders, autoRead, autoTest, stop, quit)
    0xEE  testRes    fw->host  text
    0x9F  debug      fw->host  text

Bitmap: needle k (0 = leftmost) is bit k % 8 (LSB first) of byte k // 8; 1 = selected. indState: state is the
firmware's (wait_for_machine 0, init 1, ready 2, knit 3, test 4, error 5); carriage Knit 0, Lace 1, Garter 2,
0xFF none; direction Left 0, Right 1, 0xFF none; position counts needles from the left end of the bed with an
offset of END_OFFSET (28 on KH910/930, 5 on KH270): the carriage centre is over needle position - END_OFFSET.

Errors: ``ProtocolError`` (a ValueError) names the message, the byte and what was expected.
"""
from __future__ import annotations

from dataclasses import dataclass, field

END, ESC, ESC_END, ESC_ESC = 0xC0, 0xDB, 0xDC, 0xDD
API_VERSION = 6
BAUD = 115200
MACHINES = {"KH910": 0, "KH930": 1, "KH270": 2}
MACHINE_NAMES = {v: k for k, v in MACHINES.items()}
NUM_NEEDLES = {0: 200, 1: 200, 2: 112}
LINE_BYTES = {0: 25, 1: 25, 2: 14}
END_OFFSET = {0: 28, 1: 28, 2: 5}
END_OF_LINE_OFFSET = {0: 12, 1: 12, 2: 6}
FW_STATES = ("wait_for_machine", "init", "ready", "knit", "test", "error")
CARRIAGES = {0: "knit", 1: "lace", 2: "garter", 0xFF: ""}
LEFT, RIGHT, NO_DIRECTION = 0, 1, 0xFF
ERRORS = {0x00: "success", 0x01: "expected_longer_message", 0x02: "unrecognized_msgid", 0x03: "unexpected_msgid",
          0x04: "checksum_error", 0x10: "machine_type_invalid", 0x11: "needle_value_invalid",
          0x12: "null_pointer_argument", 0x13: "argument_invalid", 0x20: "no_machine_type", 0x21: "no_carriage",
          0x22: "no_direction", 0x23: "no_beltshift", 0xE0: "machine_state_init", 0xE1: "machine_state_ready",
          0xE2: "machine_state_knit", 0xE3: "machine_state_test", 0xEF: "wrong_machine_state", 0xF0: "warning",
          0xF1: "recoverable_error", 0xF2: "critical_error", 0xF3: "fatal_error", 0xFF: "unspecified_failure"}


class ProtocolError(ValueError):
    """A frame or message that is not valid AYAB; the text names the message and the byte."""

    def __init__(self, message: str, code: str = "protocol"):
        super().__init__(message)
        self.code = code


def crc8(data: bytes) -> int:
    crc = 0
    for byte in data:
        for _ in range(8):
            mix = (crc ^ byte) & 0x01
            crc >>= 1
            if mix:
                crc ^= 0x8C
            byte >>= 1
    return crc


# -- SLIP ---------------------------------------------------------------------------------------------------------
def slip_encode(payload: bytes) -> bytes:
    out = bytearray([END])  # a leading END flushes line noise, as RFC 1055 suggests
    for b in payload:
        if b == END:
            out += bytes([ESC, ESC_END])
        elif b == ESC:
            out += bytes([ESC, ESC_ESC])
        else:
            out.append(b)
    out.append(END)
    return bytes(out)


class SlipDecoder:
    """Bytes in (any chunking) -> complete frames out. Empty frames are skipped; a bad escape is an error."""

    MAX_FRAME = 256

    def __init__(self):
        self._buf = bytearray()
        self._esc = False

    def feed(self, data: bytes) -> list[bytes]:
        frames = []
        for b in data:
            if self._esc:
                self._esc = False
                if b == ESC_END:
                    self._buf.append(END)
                elif b == ESC_ESC:
                    self._buf.append(ESC)
                else:
                    self._buf.clear()
                    raise ProtocolError(f"SLIP: byte 0x{b:02X} after ESC (expected 0xDC or 0xDD); frame dropped",
                                        "framing")
            elif b == ESC:
                self._esc = True
            elif b == END:
                if self._buf:
                    frames.append(bytes(self._buf))
                    self._buf.clear()
            else:
                self._buf.append(b)
                if len(self._buf) > self.MAX_FRAME:
                    self._buf.clear()
                    raise ProtocolError(f"SLIP: frame longer than {self.MAX_FRAME} bytes without END; dropped",
                                        "framing")
        return frames


# -- messages -----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Msg:
    """A decoded message: its name and fields (see the table in the module docstring)."""

    name: str
    fields: dict = field(default_factory=dict)

    def __getitem__(self, k):
        return self.fields[k]


# name -> (id, fixed length incl. id and crc (None = variable), has crc, field layout)
# layout items: (field, kind) with kind 'u8', 'u16' (big-endian), 'bitmap', 'suffix' (16 chars + NUL), 'text'
SPEC = {
    "reqInfo": (0x03, 1, False, ()),
    "cnfInfo": (0xC3, 22, False, (("api", "u8"), ("major", "u8"), ("minor", "u8"), ("patch", "u8"),
                                  ("suffix", "suffix"))),
    "reqInit": (0x05, 3, True, (("machine", "u8"),)),
    "cnfInit": (0xC5, 2, False, (("error", "u8"),)),
    "reqStart": (0x01, 5, True, (("start_needle", "u8"), ("stop_needle", "u8"), ("flags", "u8"))),
    "cnfStart": (0xC1, 2, False, (("error", "u8"),)),
    "reqLine": (0x82, 3, False, (("line", "u8"), ("error", "u8"))),
    "cnfLine": (0x42, None, True, (("line", "u8"), ("color", "u8"), ("flags", "u8"), ("bitmap", "bitmap"))),
    "indState": (0x84, 10, False, (("error", "u8"), ("state", "u8"), ("hall_left", "u16"), ("hall_right", "u16"),
                                   ("carriage", "u8"), ("position", "u8"), ("direction", "u8"))),
    "reqTest": (0x04, 2, False, (("machine", "u8"),)),
    "cnfTest": (0xC4, 2, False, (("error", "u8"),)),
    "helpCmd": (0x25, 1, False, ()),
    "sendCmd": (0x26, 1, False, ()),
    "beepCmd": (0x27, 1, False, ()),
    "setSingleCmd": (0x28, 3, False, (("solenoid", "u8"), ("value", "u8"))),
    "setAllCmd": (0x29, 3, False, (("solenoids", "u16"),)),
    "readEOLsensorsCmd": (0x2A, 1, False, ()),
    "readEncodersCmd": (0x2B, 1, False, ()),
    "autoReadCmd": (0x2C, 1, False, ()),
    "autoTestCmd": (0x2D, 1, False, ()),
    "stopCmd": (0x2E, 1, False, ()),
    "quitCmd": (0x2F, 1, False, ()),
    "testRes": (0xEE, None, False, (("text", "text"),)),
    "debug": (0x9F, None, False, (("text", "text"),)),
}
BY_ID = {v[0]: k for k, v in SPEC.items()}
CNFLINE_LENGTHS = {4 + n + 1: n for n in set(LINE_BYTES.values())}  # total length -> bitmap bytes


def encode(name: str, **fields) -> bytes:
    """Message payload (id, fields, crc), not yet framed. Missing fields are an error; values are range-checked."""
    if name not in SPEC:
        raise ProtocolError(f"unknown AYAB message {name!r} (known: {', '.join(SPEC)})", "unknown_id")
    mid, length, has_crc, layout = SPEC[name]
    out = bytearray([mid])
    names = {f for f, _ in layout}
    extra = set(fields) - names
    if extra:
        raise ProtocolError(f"{name}: unknown field(s) {sorted(extra)} (fields: {sorted(names)})", "bad_field")
    for f, kind in layout:
        if f not in fields:
            raise ProtocolError(f"{name}: field {f!r} is missing", "bad_field")
        v = fields[f]
        if kind == "u8":
            if not (isinstance(v, int) and 0 <= v <= 0xFF):
                raise ProtocolError(f"{name}.{f} must be an integer 0..255, got {v!r}", "bad_field")
            out.append(v)
        elif kind == "u16":
            if not (isinstance(v, int) and 0 <= v <= 0xFFFF):
                raise ProtocolError(f"{name}.{f} must be an integer 0..65535, got {v!r}", "bad_field")
            out += bytes([v >> 8, v & 0xFF])
        elif kind == "bitmap":
            b = bytes(v)
            if len(b) not in LINE_BYTES.values():
                raise ProtocolError(f"{name}.bitmap must be 25 bytes (KH910/930) or 14 (KH270), got {len(b)}",
                                    "bad_length")
            out += b
        elif kind == "suffix":
            s = str(v).encode("ascii", "replace")[:16]
            out += s + bytes(17 - len(s))
        else:
            out += str(v).encode("utf-8", "replace")
    if has_crc:
        out.append(crc8(bytes(out)))
    if length is not None and len(out) != length:  # a bug in SPEC, never user input
        raise AssertionError(f"{name}: encoded {len(out)} bytes, spec says {length}")
    return bytes(out)


def frame(name: str, **fields) -> bytes:
    return slip_encode(encode(name, **fields))


def decode(payload: bytes) -> Msg:
    """One message from a frame's payload. ProtocolError for an unknown id, a wrong length or a bad CRC."""
    if not payload:
        raise ProtocolError("empty message (no id byte)", "bad_length")
    mid = payload[0]
    if mid not in BY_ID:
        raise ProtocolError(f"unknown message id 0x{mid:02X} ({len(payload)} bytes)", "unknown_id")
    name = BY_ID[mid]
    _, length, has_crc, layout = SPEC[name]
    n = len(payload)
    bitmap_len = 0
    if name == "cnfLine":
        if n not in CNFLINE_LENGTHS:
            raise ProtocolError(f"cnfLine: {n} bytes, expected {' or '.join(map(str, sorted(CNFLINE_LENGTHS)))} "
                                f"(4 header bytes, a 25- or 14-byte bitmap, crc)", "bad_length")
        bitmap_len = CNFLINE_LENGTHS[n]
    elif length is not None and n != length:
        raise ProtocolError(f"{name} (0x{mid:02X}): {n} bytes, expected {length}", "bad_length")
    if has_crc:
        want = crc8(payload[:-1])
        if payload[-1] != want:
            raise ProtocolError(f"{name} (0x{mid:02X}): CRC 0x{payload[-1]:02X} does not match 0x{want:02X} "
                                f"computed over bytes 0..{n - 2}", "checksum")
    fields, i = {}, 1
    for f, kind in layout:
        if kind == "u8":
            fields[f] = payload[i]
            i += 1
        elif kind == "u16":
            fields[f] = (payload[i] << 8) | payload[i + 1]
            i += 2
        elif kind == "bitmap":
            fields[f] = bytes(payload[i:i + bitmap_len])
            i += bitmap_len
        elif kind == "suffix":
            fields[f] = payload[i:i + 16].split(b"\0", 1)[0].decode("ascii", "replace")
            i += 17
        else:
            fields[f] = payload[i:].decode("utf-8", "replace")
            i = n
    return Msg(name, fields)


# -- bitmaps ------------------------------------------------------------------------------------------------------
def bitmap(selected, machine: int = 0) -> bytes:
    """Selection (indices of selected needles, 0 = leftmost) -> the cnfLine bitmap of that machine."""
    n = LINE_BYTES[machine]
    out = bytearray(n)
    for k in selected:
        if not 0 <= k < 8 * n:
            raise ProtocolError(f"needle {k} is outside the bitmap (0..{8 * n - 1})", "bad_field")
        out[k // 8] |= 1 << (k % 8)
    return bytes(out)


def selected(bm: bytes) -> list[int]:
    return [k for k in range(8 * len(bm)) if bm[k // 8] >> (k % 8) & 1]
