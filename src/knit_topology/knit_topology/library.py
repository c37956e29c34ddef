"""Format detection, file loading and the shipped library of named tyings (patterns/)."""
from __future__ import annotations

import os
from pathlib import Path

from .alphabet import parse_alphabet
from .errors import LimitError, PatternError
from .knitout import parse_knitout
from ._text import DEFAULT_LIMITS

PATTERN_DIR = Path(__file__).resolve().parent / "patterns"
_EXT = {".knit": "alphabet", ".k": "knitout"}


def detect_format(text: str | bytes) -> str:
    """'knitout' if the text starts with ';!knitout-' (after an optional BOM), else 'alphabet'."""
    head = text[:32]
    if isinstance(head, (bytes, bytearray)):
        head = bytes(head).lstrip(b"\xef\xbb\xbf").lstrip()
        return "knitout" if head.startswith(b";!knitout-") else "alphabet"
    return "knitout" if head.lstrip("\ufeff").lstrip().startswith(";!knitout-") else "alphabet"


def parse(text: str | bytes, format: str | None = None, source: str = "<text>", **limits):
    """Parse alphabet or knitout text; ``format`` None detects it from the first line."""
    fmt = format or detect_format(text)
    if fmt == "alphabet":
        return parse_alphabet(text, source=source, **limits)
    if fmt == "knitout":
        return parse_knitout(text, source=source, **limits)
    raise ValueError(f"unknown pattern format {format!r} (expected 'alphabet' or 'knitout')")


def load_file(path: str | os.PathLike, format: str | None = None, **limits):
    """Read and parse a pattern file; .knit = alphabet, .k = knitout, else detected.

    The size limit is checked on the file's size before it is read, and again on what was read.
    """
    p = Path(path)
    source = str(path)
    max_bytes = int(limits.get("max_bytes", DEFAULT_LIMITS["max_bytes"]))
    try:
        size = p.stat().st_size
        if size > max_bytes:
            raise LimitError(f"pattern file is {size} bytes, over the limit of {max_bytes} bytes",
                             source=source, code="too-large")
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)  # the file may grow between stat and read
    except OSError as e:
        raise PatternError(f"cannot read pattern file: {e.strerror or e}", source=source, code="io") from None
    fmt = format or _EXT.get(p.suffix.lower())
    return parse(data, format=fmt, source=source, **limits)


def named_tyings(format: str = "alphabet") -> list[str]:
    """Names of the shipped tyings ('jersey', 'rib1x1', ...) in a format (alphabet or knitout)."""
    ext = {"alphabet": ".knit", "knitout": ".k"}[format]
    return sorted(f.stem for f in PATTERN_DIR.glob("*" + ext))


def pattern_path(name: str) -> Path:
    """Path of a shipped pattern: 'jersey' (alphabet), 'jersey.knit' or 'jersey.k' (knitout twin)."""
    base = Path(name).name
    cands = [PATTERN_DIR / base] if Path(base).suffix in _EXT else [PATTERN_DIR / (base + ".knit"),
                                                                      PATTERN_DIR / (base + ".k")]
    for c in cands:
        if c.is_file():
            return c
    raise PatternError(f"no named tying {name!r} (available: {', '.join(named_tyings())})",
                       source=str(name), code="unknown-tying")


def load_named(name: str, **limits):
    """Topology of a shipped tying, e.g. ``load_named('rib2x2')`` or ``load_named('cable.k')``."""
    p = pattern_path(name)
    topo = load_file(p, **limits)
    return topo


def pattern_text(name: str) -> str:
    """The exact text of a shipped pattern (for messages that carry the source text)."""
    return pattern_path(name).read_text(encoding="utf-8")


named_text = pattern_text  # the name the pattern node imports
