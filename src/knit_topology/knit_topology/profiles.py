"""Machine profiles: what a knitting machine can do (beds, needles, racking, carriers, sliders).

A profile is a small YAML file (``profiles/*.yaml`` ships legacy, swg_vbed, kniterate, brother_single_bed; any
path to a YAML file with the same keys works too). A pattern selects one by name or alias in its machine header
(knitout ``;;Machine: SWG091N2``, alphabet ``@machine kniterate``); the caller's ``machine=`` argument (the
pattern node's ``machine`` parameter, a scene's ``pattern.machine``) overrides the header. Nothing named: the
``legacy`` profile, the twin's original limits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from .errors import PatternError

PROFILE_DIR = Path(__file__).resolve().parent / "profiles"
DEFAULT_PROFILE = "legacy"
_KEYS = {"name", "description", "aliases", "gauge", "beds", "needles", "max_rack", "rack_fractions", "carriers",
         "sliders", "loops_per_needle"}


class ProfileError(PatternError):
    """A machine profile that cannot be found or read."""

    code = "profile"


@dataclass(frozen=True)
class MachineProfile:
    name: str
    description: str = ""
    aliases: tuple[str, ...] = ()
    gauge: float = 0.0                     # needles per inch, 0 = unknown
    beds: int = 2                          # 2 = V-bed, 1 = single bed (front only)
    needles: int = 200                     # needles per bed
    max_rack: float = 4.0                  # |racking| in needles
    rack_fractions: tuple[float, ...] | None = None   # allowed racking - floor(racking); None = any
    carriers: tuple[str, ...] | None = None           # carrier names; None = any names and number
    sliders: bool = False
    loops_per_needle: int = 0              # warn above this many loops on one needle; 0 = never

    def rack_allowed(self, rack: float) -> bool:
        if self.rack_fractions is None:
            return True
        frac = rack - math.floor(rack)
        return any(abs(frac - f) < 1e-9 for f in self.rack_fractions)

    def rack_text(self) -> str:
        if self.rack_fractions is None:
            return "any fraction"
        fr = [f for f in self.rack_fractions if f]
        return "whole needles" + (" or + " + " / + ".join(f"{f:g}" for f in fr) if fr else " only")


def names() -> list[str]:
    """Names of the shipped profiles."""
    return sorted(p.stem for p in PROFILE_DIR.glob("*.yaml"))


def load_profile(spec: str | MachineProfile | None = None) -> MachineProfile:
    """A profile by name, alias (case-insensitive) or YAML path; None or '' = the default (legacy)."""
    if isinstance(spec, MachineProfile):
        return spec
    spec = (spec or DEFAULT_PROFILE).strip()
    if spec.endswith((".yaml", ".yml")) and ("/" in spec or Path(spec).is_file()):
        return _read(str(Path(spec).resolve()))
    found = find(spec)
    if found is None:
        raise ProfileError(f"no machine profile {spec!r} (shipped: {', '.join(names())}; or a path to a .yaml)",
                           source=spec, code="unknown-machine")
    return found


def find(name: str) -> MachineProfile | None:
    """The shipped profile whose name or alias is ``name`` (case-insensitive), else None."""
    key = name.strip().lower()
    for n in names():
        p = _read(str(PROFILE_DIR / f"{n}.yaml"))
        if key == p.name.lower() or key in (a.lower() for a in p.aliases):
            return p
    return None


@lru_cache(maxsize=32)
def _read(path: str) -> MachineProfile:
    import yaml  # only when a profile is read

    try:
        with open(path, encoding="utf-8") as f:
            d = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise ProfileError(f"cannot read machine profile: {e}", source=path, code="profile") from None
    if not isinstance(d, dict) or "name" not in d:
        raise ProfileError("a machine profile is a mapping with at least 'name'", source=path)
    unknown = set(d) - _KEYS
    if unknown:
        raise ProfileError(f"unknown profile key(s) {sorted(unknown)} (expected some of {sorted(_KEYS)})",
                           source=path)
    try:
        carriers = d.get("carriers")
        fr = d.get("rack_fractions")
        p = MachineProfile(
            name=str(d["name"]), description=str(d.get("description", "")),
            aliases=tuple(str(a) for a in d.get("aliases") or ()), gauge=float(d.get("gauge") or 0.0),
            beds=int(d.get("beds", 2)), needles=int(d.get("needles", 200)), max_rack=float(d.get("max_rack", 4)),
            rack_fractions=None if fr is None else tuple(float(x) for x in fr),
            carriers=None if carriers is None else tuple(str(c) for c in carriers),
            sliders=bool(d.get("sliders", False)), loops_per_needle=int(d.get("loops_per_needle") or 0))
    except (TypeError, ValueError) as e:
        raise ProfileError(f"bad value in machine profile: {e}", source=path) from None
    if p.beds not in (1, 2) or p.needles < 1 or p.max_rack < 0 or p.loops_per_needle < 0:
        raise ProfileError("profile needs beds 1 or 2, needles >= 1, max_rack >= 0, loops_per_needle >= 0",
                           source=path)
    return p


def select(requested: str | MachineProfile | None, header_value: str | None, where: str):
    """(profile, warning text or None) for a caller's choice and the pattern's machine header."""
    if requested:
        prof = load_profile(requested)
        if header_value:
            named = find(header_value)
            if named is not None and named.name != prof.name:
                return prof, (f"the pattern names machine {header_value!r} ({named.name}); using profile "
                              f"{prof.name!r} as requested")
        return prof, None
    if header_value:
        named = find(header_value)
        if named is not None:
            return named, None
        return load_profile(DEFAULT_PROFILE), (
            f"unknown machine {header_value!r} in {where}: using the {DEFAULT_PROFILE!r} profile "
            f"(profiles: {', '.join(names())}; select one with machine=NAME)")
    return load_profile(DEFAULT_PROFILE), None
