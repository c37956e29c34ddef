"""Input hygiene shared by both parsers: work budgets, UTF-8 decoding, line iteration (strings or files)."""
from __future__ import annotations

import re

from .errors import LimitError, PatternEncodingError, PatternSyntaxError, over_limit

# Work budgets: each bounds the work of a stage, and each is checked as soon as it can be counted, before
# the work it bounds (README "Limits"). Measured on this machine: 200,000 loops parse in about 1-2 s.
DEFAULT_LIMITS = {
    "max_bytes": 8 << 20,         # pattern text: a several-MB garment program fits (2.7 MB parse in ~3.5 s)
    "max_rows": 10_000,           # rows: carriage passes that form loops (alphabet: lines after repeats)
    "max_loops": 200_000,         # loops formed (counted from the program before the machine runs)
    "max_transfers": 500_000,     # transfer operations (xfer, split, T/t), empty ones included
    "max_loop_moves": 2_000_000,  # loops carried by transfers, summed (the size of the transfer record)
    "max_stack": 64,              # loops held on one needle (stacked tucks, decreases)
}
# Machine choice and behaviour (not budgets). max_needles / max_rack override the profile's when given.
OPTIONS = {
    "machine": "",                # profile name, alias or YAML path; "" = the pattern's header, else legacy
    "max_needles": None,
    "max_rack": None,
    "empty_transfer": "warn",     # transfer from an empty needle: "warn" (no-op), "error" or "ignore"
    "allow_empty_transfer": None,  # old spelling: True = "ignore", False = "error"
}


def limits(source: str, overrides: dict) -> dict:
    unknown = set(overrides) - set(DEFAULT_LIMITS) - set(OPTIONS)
    if unknown:
        raise TypeError(f"unknown limit(s) {sorted(unknown)}; expected some of "
                        f"{sorted(DEFAULT_LIMITS) + sorted(OPTIONS)}")
    out = dict(DEFAULT_LIMITS)
    out.update(OPTIONS)
    out.update({k: v for k, v in overrides.items() if v is not None or k in OPTIONS})
    for k in DEFAULT_LIMITS:
        if out[k] is None:
            out[k] = DEFAULT_LIMITS[k]
    if out["allow_empty_transfer"] is not None:
        out["empty_transfer"] = "ignore" if out["allow_empty_transfer"] else "error"
    if out["empty_transfer"] not in ("warn", "error", "ignore"):
        raise TypeError(f"empty_transfer must be 'warn', 'error' or 'ignore', not {out['empty_transfer']!r}")
    return out


def check_bytes(n: int, source: str, max_bytes: int) -> None:
    if n > max_bytes:
        raise LimitError(f"pattern is {n:,} bytes, over the limit max_bytes={max_bytes:,} (raise it with the "
                         f"max_bytes= argument or the pattern node's ROS parameter max_bytes)", source=source,
                         code="too-large", limit="max_bytes", value=max_bytes, count=n)


def decode(text: str | bytes | bytearray | memoryview, source: str, max_bytes: int) -> str:
    """Return the text as str, or raise a typed error (size, encoding, empty)."""
    if isinstance(text, (bytes, bytearray, memoryview)):
        data = bytes(text)
        check_bytes(len(data), source, max_bytes)
        try:
            s = data.decode("utf-8")
        except UnicodeDecodeError as e:
            raise _encoding_error(data, e.start, e.reason, source, 0) from None
    elif isinstance(text, str):
        s = text
        if len(s) > max_bytes // 4:  # a char is at most 4 UTF-8 bytes: only measure when it can matter
            try:
                n = len(s.encode("utf-8"))
            except UnicodeEncodeError as e:
                prefix = s[:e.start]
                raise PatternEncodingError("text contains a lone surrogate (not encodable as UTF-8)",
                                           source=source, line=prefix.count("\n") + 1,
                                           column=e.start - (prefix.rfind("\n") + 1) + 1) from None
            check_bytes(n, source, max_bytes)
    else:
        raise TypeError(f"pattern text must be str or bytes, not {type(text).__name__}")
    if s.startswith("\ufeff"):
        s = s[1:]
    if not s.strip():
        raise PatternSyntaxError("empty pattern (no rows)", source=source, code="empty")
    return s


def _encoding_error(data: bytes, start: int, reason: str, source: str, line0: int) -> PatternEncodingError:
    prefix = data[:start]
    line = line0 + prefix.count(b"\n") + 1
    col = len(prefix) - (prefix.rfind(b"\n") + 1) + 1  # byte column within the line
    return PatternEncodingError(f"byte 0x{data[start]:02x} is not valid UTF-8 ({reason})", source=source,
                                line=line, column=col)


def lines(s: str):
    """(1-based line number, line without its end-of-line) for \\n, \\r\\n and \\r endings; lazily."""
    if "\r" in s:
        s = s.replace("\r\n", "\n").replace("\r", "\n")
    start, ln, find = 0, 1, s.find
    while True:
        j = find("\n", start)
        if j < 0:
            yield ln, s[start:]
            return
        yield ln, s[start:j]
        start, ln = j + 1, ln + 1


def file_lines(f, source: str):
    """Stream (line number, text) from a binary file object, decoding line by line (LF or CRLF)."""
    ln = 0
    for raw in f:
        ln += 1
        if ln == 1 and raw.startswith(b"\xef\xbb\xbf"):
            raw = raw[3:]
        if raw.endswith(b"\n"):
            raw = raw[:-1]
        if raw.endswith(b"\r"):
            raw = raw[:-1]
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise _encoding_error(raw, e.start, e.reason, source, ln - 1) from None
        if "\r" in text:   # old-Mac CR endings inside one LF line: split them too
            for part in text.split("\r"):
                yield ln, part
                ln += 1
            ln -= 1
            continue
        yield ln, text


# Counting first: loop-forming and transfer operations of a knitout program, at C speed, before parsing.
_LOOP_OPS = re.compile(rb"^[ \t]*(?:knit|tuck|split)[ \t]", re.M)
_XFER_OPS = re.compile(rb"^[ \t]*(?:xfer|split)[ \t]", re.M)
_LOOP_OPS_S = re.compile(_LOOP_OPS.pattern.decode(), re.M)
_XFER_OPS_S = re.compile(_XFER_OPS.pattern.decode(), re.M)


def knitout_counts(chunks) -> tuple[int, int]:
    """(loop-forming ops, transfer ops) over chunks (bytes or str) that each end at a line end (upper bounds)."""
    loops = xfers = 0
    for c in chunks:
        lo, xf = (_LOOP_OPS, _XFER_OPS) if isinstance(c, bytes) else (_LOOP_OPS_S, _XFER_OPS_S)
        loops += sum(1 for _ in lo.finditer(c))
        xfers += sum(1 for _ in xf.finditer(c))
    return loops, xfers


def file_chunks(f, size: int = 1 << 20):
    """Binary chunks of about ``size`` bytes, each ending at a line end."""
    rest = b""
    while True:
        block = f.read(size)
        if not block:
            if rest:
                yield rest
            return
        block = rest + block
        cut = block.rfind(b"\n") + 1
        if cut == 0:
            rest = block
            continue
        yield block[:cut]
        rest = block[cut:]


def check_counts(loops: int, xfers: int, lim: dict, source: str) -> None:
    if loops > lim["max_loops"]:
        raise over_limit("loop-forming operations (knit/tuck/split)", loops, "max_loops", lim["max_loops"],
                         source=source, code="too-many-loops")
    if xfers > lim["max_transfers"]:
        raise over_limit("transfer operations (xfer/split)", xfers, "max_transfers", lim["max_transfers"],
                         source=source, code="too-many-transfers")
