"""Input hygiene shared by both parsers: size limit, UTF-8 decoding, limits defaults."""
from __future__ import annotations

from .errors import LimitError, PatternEncodingError, PatternSyntaxError

DEFAULT_LIMITS = {
    "max_bytes": 1 << 20,     # 1 MiB of pattern text
    "max_needles": 200,       # needles per bed (alphabet: needles 0..199; knitout: width of used range)
    "max_rack": 4.0,          # |racking| in needles (SWG-class V-bed)
    "max_rows": 10_000,       # lines after expanding repeats (alphabet)
    "max_loops": 500_000,     # loops formed
    "allow_empty_transfer": False,
}


def limits(source: str, overrides: dict) -> dict:
    unknown = set(overrides) - set(DEFAULT_LIMITS)
    if unknown:
        raise TypeError(f"unknown limit(s) {sorted(unknown)}; expected some of {sorted(DEFAULT_LIMITS)}")
    out = dict(DEFAULT_LIMITS)
    out.update(overrides)
    return out


def decode(text: str | bytes | bytearray | memoryview, source: str, max_bytes: int) -> str:
    """Return the text as str, or raise a typed error (size, encoding, empty)."""
    if isinstance(text, (bytes, bytearray, memoryview)):
        data = bytes(text)
        if len(data) > max_bytes:
            raise LimitError(f"pattern is {len(data)} bytes, over the limit of {max_bytes} bytes",
                             source=source, code="too-large")
        try:
            s = data.decode("utf-8")
        except UnicodeDecodeError as e:
            prefix = data[:e.start]
            line = prefix.count(b"\n") + 1
            col = len(prefix) - (prefix.rfind(b"\n") + 1) + 1  # byte column within the line
            raise PatternEncodingError(f"byte 0x{data[e.start]:02x} is not valid UTF-8 ({e.reason})",
                                       source=source, line=line, column=col) from None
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
            if n > max_bytes:
                raise LimitError(f"pattern is {n} bytes, over the limit of {max_bytes} bytes",
                                 source=source, code="too-large")
    else:
        raise TypeError(f"pattern text must be str or bytes, not {type(text).__name__}")
    if s.startswith("\ufeff"):
        s = s[1:]
    if not s.strip():
        raise PatternSyntaxError("empty pattern (no rows)", source=source, code="empty")
    return s


def lines(s: str):
    """(1-based line number, line without its end-of-line) for \\n, \\r\\n and \\r endings."""
    return enumerate(s.replace("\r\n", "\n").replace("\r", "\n").split("\n"), 1)
