"""Helpers of the knit_machine tests (a uniquely named module: conftest names collide in a whole-tree run)."""
from knit_machine.events import parse_fault
from knit_machine.growth import Twin
from knit_machine.virtual import Pace, VirtualMachine

FAST = Pace(carriage_speed=1.0, row_time=0.1)


def rib2x2_knitout(width: int = 8, rows: int = 6) -> str:
    """A 2x2 rib on two beds in knitout: front needles c % 4 in (0, 1), back needles the others."""
    out = [";!knitout-2", ";;Machine: virtual", ";;Gauge: 10", ";;Carriers: 1 2 3", "inhook 3"]
    for r in range(rows):
        d = "+" if r % 2 == 0 else "-"
        cols = range(width) if r % 2 == 0 else reversed(range(width))
        out += [f"knit {d} {'f' if c % 4 in (0, 1) else 'b'}{c} 3" for c in cols]
        if r == 0:
            out.append("releasehook 3")
    out.append("outhook 3")
    return "\n".join(out) + "\n"


def knit(program, faults=(), dt=0.02, resume=False, max_steps=200000, pace=FAST, profile=None):
    """Run a program through the virtual machine into a twin; returns (vm, twin, events, verdicts, steps)."""
    vm = VirtualMachine(program, pace, profile, [parse_fault(f) if isinstance(f, str) else f for f in faults])
    twin = Twin()
    events, verdicts = list(vm.start_events()), []
    verdicts += twin.feed_all(events)
    steps = 0
    while not vm.done and steps < max_steps:
        new = vm.advance(dt)
        events += new
        verdicts += twin.feed_all(new)
        steps += 1
        if vm.state in (4, 5):  # PAUSED / ERROR
            if not resume or vm.resume() != "resumed":
                break
    return vm, twin, events, verdicts, steps
