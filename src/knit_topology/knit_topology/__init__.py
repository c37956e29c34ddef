"""knit_topology: knitting patterns (point-paper alphabet, knitout) -> machine-checked loop topology.

Pure library (no ROS). Public API::

    parse_alphabet(text, source="<text>", **limits) -> Topology
    parse_knitout(text, source="<text>", **limits) -> Topology
    parse(text, format=None, source="<text>", **limits) -> Topology   # detects ';!knitout-'
    load_file(path, format=None, **limits) -> Topology                # .knit / .k / detect
    named_tyings(format="alphabet") -> list[str];  load_named(name) -> Topology
    convert.to_fields(topo) / convert.from_fields(fields)            # knit_interfaces/Topology
    errors.PatternError (+ PatternSyntaxError, PatternEncodingError, MachineError, UnsupportedError, LimitError)

Limits (keyword arguments): max_bytes, max_needles, max_rack, max_rows, max_loops, allow_empty_transfer.
"""
from . import convert, errors
from .alphabet import parse_alphabet
from .compare import fabric_diff, fabric_key, same_fabric
from .errors import (LimitError, MachineError, PatternEncodingError, PatternError, PatternSyntaxError,
                     UnsupportedError)
from .knitout import parse_knitout
from .library import (detect_format, load_file, load_named, named_text, named_tyings, parse, pattern_path,
                      pattern_text)
from ._text import DEFAULT_LIMITS
from .model import Bed, Loop, LoopKind, Row, Topology, Transfer

__all__ = [
    "parse_alphabet", "parse_knitout", "parse", "detect_format", "load_file", "load_named", "named_tyings",
    "pattern_path", "pattern_text", "named_text", "fabric_key", "fabric_diff", "same_fabric", "DEFAULT_LIMITS",
    "PatternError", "PatternSyntaxError", "PatternEncodingError", "MachineError", "UnsupportedError",
    "LimitError", "Bed", "Loop", "LoopKind", "Row", "Topology", "Transfer",
]
