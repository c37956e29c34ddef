"""Scene files: what to knit, what it is made of, which effects to simulate, how to integrate and run.

A scene is YAML with these top-level keys (all SI units; anything else is an error naming the key):

    name: hanging_swatch            # optional, defaults to the file stem
    description: free text          # optional
    pattern:                        # exactly one of:
      tying: jersey20               #   a named tying shipped with knit_topology
      file: my_pattern.knit         #   a pattern file (alphabet .knit or knitout .k), relative to the scene file
      machine: kniterate            # optional machine profile (knit_topology.profiles: name, alias or a YAML path
                                    #   relative to the scene file); default: the program's header, else legacy
    geometry: {...}                 # knit_geometry.GeometryParams fields (e.g. yarn_radius: 2.5e-4  # m)
    material: {...}                 # knit_sim material fields (e.g. youngs_modulus: 1.0e7  # Pa)
    effects:                        # ONLY these are built; a name alone or a name with parameters
      - gravity
      - stretching
      - pins: {select: top_row}
    integrator: {name: implicit_euler, dt: 1.0e-3, ...}   # s
    run:
      duration: 10.0                # s of simulated time; 0 = until stopped
      output_rate: 30.0             # Hz of published yarn states
      real_time_factor: 1.0         # sim seconds per wall second; 0 = as fast as possible
      reaction_forces: false        # report the force of pins / prescribed motion on the fabric (N)
    machine:                        # optional: follow a knitting machine instead of a pattern (knit_machine):
      source: virtual               #   virtual (knits `pattern` at the pace below) or ayab (a serial device)
      carriage_speed: 0.5           #   m/s; any other key is a parameter of that machine node

This module is the scene schema: keys, types, ranges of `run`, effect names against knit_sim.EFFECTS and the
integrator section (by knit_sim.model.check_integrator and check_options), all at load time; each effect validates
its own parameters when the model is built (knit_sim.rest_input.build_model) and its errors are re-raised naming the
scene key.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources

import yaml

from .effects import EFFECTS
from .errors import ModelError
from .model import IntegratorOptions, check_integrator, check_options

DEFAULT_SCENE = "hanging_swatch"
_TOP = {"name", "description", "pattern", "geometry", "material", "effects", "integrator", "run",
        "machine", "relax"}
# relax: start from the fabric's relaxed shape (knit_sim.relax): N, steps, s of wall time
RELAX_DEFAULTS = {"force_tol": 1e-6, "max_steps": 200, "budget": 10.0}
_RUN = {"duration": 10.0, "output_rate": 30.0, "real_time_factor": 1.0, "reaction_forces": False}
MAX_SCENE_BYTES = 256 * 1024
MACHINE_SOURCES = ("virtual", "ayab")  # knit_machine nodes a scene's `machine:` can name
_INTEGRATOR_KEYS = {"name", "dt"} | set(IntegratorOptions.__dataclass_fields__)


class SceneError(ValueError):
    """A scene that cannot be used; the message names the file, the key and the bad value."""

    def __init__(self, message: str, *, source: str = "", key: str = ""):
        self.source, self.key = source, key
        where = ":".join(p for p in (source, key) if p)
        super().__init__(f"{where}: {message}" if where else message)
        self.code = "bad_scene"


@dataclass(frozen=True)
class EffectSpec:
    name: str
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Scene:
    name: str
    source: str                       # file path or "<builtin:name>"
    pattern: dict                     # {"tying": name} or {"file": absolute path}
    geometry: dict
    material: dict
    effects: tuple[EffectSpec, ...]
    integrator: dict
    duration: float                   # s, 0 = unbounded
    output_rate: float                # Hz
    real_time_factor: float           # 0 = as fast as possible
    description: str = ""
    reaction_forces: bool = False     # report clamp reaction forces in the diagnostics
    machine: dict = field(default_factory=dict)  # knit_machine: {} = a pattern; else what machine to follow
    relax: dict = field(default_factory=dict)    # {} = start from the rest state; else knit_sim.relax's options

    def effect(self, name: str) -> EffectSpec | None:
        return next((e for e in self.effects if e.name == name), None)


def builtin_scenes() -> list[str]:
    root = resources.files("knit_sim") / "scenes"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml"))


def builtin_path(name: str) -> str:
    return str(resources.files("knit_sim") / "scenes" / f"{name}.yaml")


def load_scene(name_or_path: str | None = None) -> Scene:
    """Load a scene by file path or built-in name (None = the embedded default)."""
    ref = name_or_path or DEFAULT_SCENE
    if os.path.sep in ref or ref.endswith((".yaml", ".yml")) or os.path.exists(ref):
        path = os.path.abspath(ref)
        if not os.path.isfile(path):
            raise SceneError("no such scene file", source=ref)
    else:
        if ref not in builtin_scenes():
            raise SceneError(f"unknown scene '{ref}' (built-in: {', '.join(builtin_scenes())})", source=ref)
        path = builtin_path(ref)
    if os.path.getsize(path) > MAX_SCENE_BYTES:
        raise SceneError(f"file over {MAX_SCENE_BYTES} bytes", source=path)
    with open(path, "rb") as f:
        raw = f.read()
    return parse_scene(raw, source=path)


def parse_scene(raw: str | bytes, *, source: str = "<text>") -> Scene:
    try:
        text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
        doc = yaml.safe_load(text)
    except UnicodeDecodeError as exc:
        raise SceneError(f"not UTF-8 (byte {exc.start})", source=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1} column {mark.column + 1}: " if mark else ""
        raise SceneError(f"{where}invalid YAML: {getattr(exc, 'problem', exc)}", source=source) from None
    if not isinstance(doc, dict):
        raise SceneError("a scene is a YAML mapping", source=source)
    unknown = sorted(set(map(str, doc)) - _TOP)
    if unknown:
        raise SceneError(f"unknown key(s) {unknown} (allowed: {sorted(_TOP)})", source=source, key=unknown[0])

    def mapping(key):
        v = doc.get(key) or {}
        if not isinstance(v, dict):
            raise SceneError(f"must be a mapping, got {type(v).__name__}", source=source, key=key)
        return dict(v)

    pattern = mapping("pattern") or {"tying": "jersey20"}
    profile = pattern.pop("machine", None)
    if set(pattern) - {"tying", "file"} or len(pattern) != 1:
        raise SceneError("give exactly one of 'tying' or 'file' (and optionally 'machine')", source=source,
                         key="pattern")
    base = os.path.dirname(source) if os.path.isfile(source) else os.getcwd()
    if "file" in pattern:
        pattern["file"] = os.path.normpath(os.path.join(base, str(pattern["file"])))
    if profile is not None:
        if not isinstance(profile, str) or not profile.strip():
            raise SceneError(f"must be a machine profile name or YAML path, got {profile!r}", source=source,
                             key="pattern.machine")
        is_path = profile.endswith((".yaml", ".yml"))
        pattern["machine"] = os.path.normpath(os.path.join(base, profile)) if is_path else profile

    effects = []
    raw_effects = doc.get("effects") or []
    if not isinstance(raw_effects, list):
        raise SceneError("must be a list of effect names or {name: {params}}", source=source, key="effects")
    for i, item in enumerate(raw_effects):
        key = f"effects[{i}]"
        if isinstance(item, str):
            name, params = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            name, params = next(iter(item.items()))
            params = params or {}
            if not isinstance(params, dict):
                raise SceneError(f"parameters of '{name}' must be a mapping", source=source, key=key)
        else:
            raise SceneError(f"expected a name or {{name: {{params}}}}, got {item!r}", source=source, key=key)
        if name not in EFFECTS:
            raise SceneError(f"unknown effect '{name}' (known: {', '.join(sorted(EFFECTS))})",
                             source=source, key=key)
        if any(e.name == name for e in effects):
            raise SceneError(f"effect '{name}' listed twice", source=source, key=key)
        effects.append(EffectSpec(str(name), dict(params)))

    integrator = mapping("integrator")
    integrator_settings(integrator, source)

    run = {**_RUN, **mapping("run")}
    for k in set(run) - set(_RUN):
        raise SceneError(f"unknown key (allowed: {sorted(_RUN)})", source=source, key=f"run.{k}")
    if not isinstance(run["reaction_forces"], bool):
        raise SceneError(f"must be true or false, got {run['reaction_forces']!r}", source=source,
                         key="run.reaction_forces")
    for k, v in run.items():
        if k == "reaction_forces":
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise SceneError(f"must be a finite number >= 0, got {v!r}", source=source, key=f"run.{k}")
    if run["output_rate"] <= 0:
        raise SceneError("must be > 0 Hz", source=source, key="run.output_rate")

    # -- machine twin (knit_machine): the machine node's parameters; knit up picks the machine graph
    machine = mapping("machine")
    if machine and machine.get("source", "virtual") not in MACHINE_SOURCES:
        raise SceneError(f"unknown machine source {machine.get('source')!r} ({', '.join(MACHINE_SOURCES)})",
                         source=source, key="machine.source")
    # --
    relax = {}
    if doc.get("relax") not in (None, False):
        given = {} if doc["relax"] is True else mapping("relax")
        for k in set(given) - set(RELAX_DEFAULTS):
            raise SceneError(f"unknown key (allowed: {sorted(RELAX_DEFAULTS)})", source=source, key=f"relax.{k}")
        relax = {**RELAX_DEFAULTS, **given}
        for k, v in relax.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise SceneError(f"must be a finite number > 0, got {v!r}", source=source, key=f"relax.{k}")
        relax["max_steps"] = int(relax["max_steps"])
    name = str(doc.get("name") or os.path.splitext(os.path.basename(source))[0])
    return Scene(name=name, source=source, pattern=pattern, geometry=mapping("geometry"),
                 material=mapping("material"), effects=tuple(effects), integrator=integrator,
                 duration=float(run["duration"]), output_rate=float(run["output_rate"]),
                 real_time_factor=float(run["real_time_factor"]), description=str(doc.get("description") or ""),
                 reaction_forces=run["reaction_forces"], machine=machine, relax=relax)


def integrator_settings(integrator: dict, source: str = "") -> tuple[str, float, IntegratorOptions]:
    """(name, dt in s, options) of a scene's integrator section; SceneError naming the key. Run at load time and again
    by build_model (a scene changed with dataclasses.replace is checked too)."""
    integ = dict(integrator)
    unknown = set(integ) - _INTEGRATOR_KEYS
    if unknown:
        raise SceneError(f"unknown key(s) {sorted(unknown)} (allowed: {sorted(_INTEGRATOR_KEYS)})",
                         source=source, key="integrator")
    name = integ.pop("name", "implicit_euler")
    dt = integ.pop("dt", 1e-2)
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        pass
    if not (isinstance(dt, float) and math.isfinite(dt) and dt > 0):
        raise SceneError(f"dt must be > 0 s, got {dt!r}", source=source, key="integrator.dt")
    try:
        check_integrator(name)
    except ModelError as exc:
        raise SceneError(str(exc), source=source, key="integrator.name") from None
    options = IntegratorOptions(**integ)
    try:
        check_options(options)
    except (ModelError, TypeError, ValueError) as exc:
        raise SceneError(str(exc), source=source, key="integrator") from None
    return name, dt, options


def node_parameters(scene: Scene) -> dict:
    """ROS 2 parameter-file content that makes the graph's nodes run this scene."""
    pattern = {"pattern_file": scene.pattern["file"]} if "file" in scene.pattern else \
        {"tying": scene.pattern["tying"], "pattern_file": ""}
    profile = {"machine": scene.pattern["machine"]} if "machine" in scene.pattern else {}
    out = {
        "pattern": {"ros__parameters": {**pattern, **profile}},
        "rest_state": {"ros__parameters": dict(scene.geometry)},
        "sim": {"ros__parameters": {"scene": scene.source}},
    }
    # -- machine twin (knit_machine): the machine node knits the scene's pattern
    if scene.machine:
        params = {k: v for k, v in scene.machine.items() if k != "source"}
        node = "ayab" if scene.machine.get("source") == "ayab" else "virtual_machine"
        out[node] = {"ros__parameters": {**pattern, **params}}
        out["machine_twin"] = {"ros__parameters": {"gap_timeout": 2.0}}
    else:  # a virtual machine started beside the pattern node (`knit up --only pattern,virtual_machine`) knits it
        out["virtual_machine"] = {"ros__parameters": dict(pattern)}
    # --
    return out
