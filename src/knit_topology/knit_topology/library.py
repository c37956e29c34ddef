"""Format detection, file loading and the shipped library of named tyings (patterns/)."""
from __future__ import annotations

import os
from pathlib import Path

from .alphabet import parse_alphabet
from .errors import PatternError
from .knitout import parse_knitout, parse_knitout_lines
from ._text import check_bytes, check_counts, file_chunks, file_lines, knitout_counts, limits as _limits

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

    The size limit is checked on the file's size before it is read. A knitout file is then counted
    (loop-forming and transfer operations, in 1 MiB chunks) and parsed as a stream of lines, never held
    whole in memory; an alphabet file (short by nature: repeats make it long) is read at once.
    """
    p = Path(path)
    source = str(path)
    lim = _limits(source, limits)
    try:
        size = p.stat().st_size
        check_bytes(size, source, lim["max_bytes"])
        with open(p, "rb") as f:
            fmt = format or _EXT.get(p.suffix.lower()) or detect_format(f.read(64))
            f.seek(0)
            if fmt != "knitout":
                data = f.read(lim["max_bytes"] + 1)  # the file may grow between stat and read
                return parse(data, format=fmt, source=source, **limits)
            check_counts(*knitout_counts(file_chunks(f)), lim, source)
            f.seek(0)
            return parse_knitout_lines(_bounded(file_lines(f, source), f, lim["max_bytes"], source), source, lim)
    except OSError as e:
        raise PatternError(f"cannot read pattern file: {e.strerror or e}", source=source, code="io") from None


def _bounded(it, f, max_bytes, source):
    """Lines of ``it`` while the file position stays within max_bytes (the file may grow while read)."""
    for i, item in enumerate(it):
        if not i & 8191 and f.tell() > max_bytes:
            check_bytes(f.tell(), source, max_bytes)
        yield item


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
