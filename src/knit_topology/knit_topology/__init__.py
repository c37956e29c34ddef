"""knit_topology: knitting patterns (point-paper alphabet, knitout) -> machine-checked loop topology.

Pure library (no ROS). Public API::

    parse_alphabet(text, source="<text>", **limits) -> Topology
    parse_knitout(text, source="<text>", **limits) -> Topology
    parse(text, format=None, source="<text>", **limits) -> Topology   # detects ';!knitout-'
    load_file(path, format=None, **limits) -> Topology                # .knit / .k / detect
    named_tyings(format="alphabet") -> list[str];  load_named(name) -> Topology
    convert.to_fields(topo) / convert.from_fields(fields)            # knit_interfaces/Topology
    errors.PatternError (+ PatternSyntaxError, PatternEncodingError, MachineError, UnsupportedError, LimitError)

Limits (keyword arguments, defaults in DEFAULT_LIMITS): max_bytes, max_rows, max_loops, max_transfers,
max_loop_moves, max_stack. Options (OPTIONS): machine (profile name / alias / YAML path), max_needles and
max_rack (override the profile's), empty_transfer ("warn", "error", "ignore").
Machine profiles: profiles.load_profile(name), profiles.names(). Warnings: Topology.warnings (PatternWarning).
"""
from . import convert, errors, profiles
from .alphabet import parse_alphabet
from .compare import fabric_diff, fabric_key, same_fabric
from .errors import (LimitError, MachineError, PatternEncodingError, PatternError, PatternSyntaxError,
                     PatternWarning, UnsupportedError)
from .knitout import parse_knitout
from .library import (detect_format, load_file, load_named, named_text, named_tyings, parse, pattern_path,
                      pattern_text)
from .profiles import MachineProfile, load_profile
from ._text import DEFAULT_LIMITS, OPTIONS
from .model import Bed, Loop, LoopKind, Row, Topology, Transfer

__all__ = [
    "parse_alphabet", "parse_knitout", "parse", "detect_format", "load_file", "load_named", "named_tyings",
    "pattern_path", "pattern_text", "named_text", "fabric_key", "fabric_diff", "same_fabric", "DEFAULT_LIMITS",
    "OPTIONS", "PatternWarning", "MachineProfile", "load_profile", "profiles",
    "PatternError", "PatternSyntaxError", "PatternEncodingError", "MachineError", "UnsupportedError",
    "LimitError", "Bed", "Loop", "LoopKind", "Row", "Topology", "Transfer",
]
