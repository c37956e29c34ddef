"""Machine events: what a knitting machine reports, in knitout's vocabulary. Pure (no ROS).

One ``Event`` per machine message; ``kind`` names the message and ``data`` holds its fields under the message's
own field names (``knit_interfaces/msg/<Type>``), so conversion to and from messages is one generic function
(``knit_machine.ros_io``). Every event that changes the fabric carries ``seq``, the machine's event counter: a
consumer applies events in seq order whichever topic they came on (DDS orders messages per topic only).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from knit_topology import profiles as kt_profiles

# kind -> (message type, topic)
KINDS = {
    "info": ("MachineInfo", "/knit/machine/info"),
    "state": ("MachineState", "/knit/machine/state"),
    "pass": ("CarriagePass", "/knit/machine/pass"),
    "op": ("NeedleOp", "/knit/machine/needle_ops"),
    "rack": ("RackingChange", "/knit/machine/racking"),
    "carrier": ("CarrierEvent", "/knit/machine/carriers"),
    "row_done": ("RowDone", "/knit/machine/row_done"),
    "fault": ("MachineFault", "/knit/machine/fault"),
    "row_request": ("RowRequest", "/knit/machine/row_request"),
    "row_command": ("RowCommand", "/knit/machine/row_command"),
}
# Events that carry seq and change what the twin grows (applied in seq order).
SEQUENCED = ("pass", "op", "rack", "carrier", "row_done", "fault")

# MachineState.state
DISCONNECTED, IDLE, READY, KNITTING, PAUSED, ERROR, DONE, TEST = range(8)
STATE_NAMES = ("DISCONNECTED", "IDLE", "READY", "KNITTING", "PAUSED", "ERROR", "DONE", "TEST")
# CarriagePass
START, END = 0, 1
KIND_KNIT, KIND_XFER, KIND_SPLIT, KIND_DROP, KIND_MIXED = range(5)
# NeedleOp
KNIT, TUCK, MISS, SPLIT, XFER, DROP = range(6)
OP_NAMES = ("knit", "tuck", "miss", "split", "xfer", "drop")
FRONT, BACK = 0, 1
# CarrierEvent
C_IN, C_OUT, C_INHOOK, C_RELEASEHOOK, C_OUTHOOK = range(5)
CARRIER_OPS = ("in", "out", "inhook", "releasehook", "outhook")
# MachineFault.severity
WARNING, RECOVERABLE, CRITICAL, FATAL = range(4)
SEVERITY_NAMES = ("WARNING", "RECOVERABLE", "CRITICAL", "FATAL")


@dataclass
class Event:
    kind: str                 # a key of KINDS
    data: dict                # message fields (no header)
    t: float = 0.0            # machine time, s (virtual machine clock; wall time for a real device)

    @property
    def seq(self) -> int:
        return int(self.data.get("seq", 0))


@dataclass(frozen=True)
class MachineProfile:
    """What MachineInfo says about a machine (SI units)."""

    model: str = "virtual"
    gauge: float = 10.0                 # needles per inch
    needles_per_bed: int = 200
    min_needle: int = 0
    beds: int = 2
    carriers: tuple[str, ...] = ("1", "2", "3", "4", "5", "6")
    max_rack: float = 4.0               # needles
    rack_step: float = 1.0              # needles; 0 = any racking (no fixed increment)
    firmware: str = ""
    api_version: int = 0

    @property
    def needle_pitch(self) -> float:
        return 0.0254 / self.gauge      # m

    def info(self, pace=None) -> Event:
        return Event("info", {
            "model": self.model, "firmware": self.firmware, "api_version": self.api_version,
            "gauge": float(self.gauge), "needle_pitch": self.needle_pitch,
            "needles_per_bed": int(self.needles_per_bed), "min_needle": int(self.min_needle),
            "beds": int(self.beds), "sliders": 0, "carriers": list(self.carriers),
            "max_rack": float(self.max_rack), "rack_step": float(self.rack_step),
            "carriage_speed": float(pace.carriage_speed) if pace else 0.0,
            "row_time": float(pace.row_time) if pace else 0.0})

    @classmethod
    def from_info(cls, d: dict) -> "MachineProfile":
        return cls(model=str(d.get("model", "")), gauge=float(d.get("gauge") or 10.0),
                   needles_per_bed=int(d.get("needles_per_bed") or 200), min_needle=int(d.get("min_needle", 0)),
                   beds=int(d.get("beds") or 2), carriers=tuple(d.get("carriers") or ("1",)),
                   max_rack=float(d.get("max_rack", 4.0)), rack_step=max(float(d.get("rack_step", 1.0)), 0.0),
                   firmware=str(d.get("firmware", "")), api_version=int(d.get("api_version", 0)))

    @classmethod
    def for_program(cls, topo_profile: str, lo: int, hi: int, carriers: tuple[str, ...] = (), **kw) -> "MachineProfile":
        """The machine a program was checked against (``Topology.profile``, a knit_topology profile name), wide
        enough for its needles lo..hi; ``kw`` overrides fields."""
        kp = kt_profiles.load_profile(topo_profile or None)
        fr = [f for f in kp.rack_fractions or () if f > 0]
        step = 0.0 if kp.rack_fractions is None else (min(fr) if fr else 1.0)
        base = dict(model="virtual", gauge=kp.gauge or 10.0, needles_per_bed=max(kp.needles, hi - min(lo, 0) + 1),
                    min_needle=min(lo, 0), beds=kp.beds, carriers=tuple(carriers or kp.carriers or ("1",)),
                    max_rack=kp.max_rack, rack_step=step)
        base.update(kw)
        return cls(**base)

    def topology_profile(self) -> kt_profiles.MachineProfile:
        """This machine as a knit_topology profile (what the twin's machine model checks operations against):
        the shipped profile of that model (else the default) with the limits the machine reports."""
        base = kt_profiles.find(self.model) if self.model else None
        base = base or kt_profiles.load_profile(None)
        return replace(base, name=self.model or base.name, gauge=float(self.gauge), beds=int(self.beds),
                       needles=max(int(self.needles_per_bed), 1), max_rack=max(float(self.max_rack), 0.0),
                       rack_fractions=_fractions(self.rack_step), carriers=tuple(self.carriers) or None,
                       sliders=False)

    def rack_allowed(self, rack: float) -> bool:
        """Whether the machine can set this racking (within max_rack, a multiple of rack_step)."""
        return abs(rack) <= self.max_rack + 1e-9 and self.topology_profile().rack_allowed(rack)


def _fractions(step: float) -> tuple[float, ...] | None:
    """Allowed racking fractions (racking - floor(racking)) for a racking increment; None = any."""
    if not step or step <= 0 or step >= 1:
        return None if not step or step <= 0 else (0.0,)
    k = round(1 / step)
    if abs(k * step - 1) > 1e-9:
        return None  # an increment that does not divide a needle: the model cannot list the fractions
    return tuple(i * step for i in range(k))


@dataclass
class Fault:
    """A fault to inject (virtual machine) or one that happened."""

    kind: str                 # "dropped_stitch", "carrier_jam" or "rack_beyond_limit"
    row: int                  # row at which it happens
    needle: int | None = None  # needle (dropped_stitch, carrier_jam); None = the middle of the row
    extra: dict = field(default_factory=dict)


FAULT_KINDS = ("dropped_stitch", "carrier_jam", "rack_beyond_limit")


def parse_fault(spec: str) -> Fault:
    """'dropped_stitch:row=3:needle=5', 'carrier_jam:row=6', 'rack_beyond_limit:row=8' -> Fault."""
    parts = [p.strip() for p in str(spec).split(":") if p.strip()]
    if not parts or parts[0] not in FAULT_KINDS:
        raise ValueError(f"fault {spec!r}: expected one of {', '.join(FAULT_KINDS)} followed by :row=R[:needle=N]")
    kv = {}
    for p in parts[1:]:
        k, sep, v = p.partition("=")
        if not sep or k not in ("row", "needle"):
            raise ValueError(f"fault {spec!r}: bad field {p!r} (expected row=R or needle=N)")
        try:
            kv[k] = int(v)
        except ValueError:
            raise ValueError(f"fault {spec!r}: {k} must be a whole number, not {v!r}") from None
    if "row" not in kv or kv["row"] < 0:
        raise ValueError(f"fault {spec!r}: needs row=R with R >= 0")
    return Fault(parts[0], kv["row"], kv.get("needle"))


class JobClock:
    """Machine time of a job whose events are not latched: it starts once ``want`` subscribers listen on every
    event topic or ``timeout`` s after the job was loaded, and never before ``delay`` s (a twin then resets on
    the job's MachineInfo before its first event arrives). Pure: the node passes the clock and subscriber counts."""

    def __init__(self, now: float, delay: float = 0.0):
        self.since, self.delay, self.last, self._said = now, delay, None, False

    @property
    def started(self) -> bool:
        return self.last is not None

    def step(self, now: float, have: int, want: int, timeout: float) -> tuple[float | None, str]:
        """(seconds since the last step, 0 at the start; None while waiting) and a note to log once while it
        waits for subscribers ('' otherwise)."""
        if self.last is None:
            waited = now - self.since
            if waited < self.delay or (have < want and waited < timeout):
                note = ""
                if have < want and waited >= self.delay and not self._said:
                    self._said = True
                    note = (f"waiting for {want} subscribers of every machine event topic ({have} now), "
                            f"at most {timeout:g} s")
                return None, note
            self.last = now
        dt, self.last = now - self.last, now
        return dt, ""

    def resume(self, now: float) -> None:
        """No machine time passes while paused."""
        if self.last is not None:
            self.last = now
