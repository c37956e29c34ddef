"""knit_machine: the live machine twin. Pure library (the *_node modules are the thin ROS adapters).

    program.load / load_file / load_named -> Program      a job as carriage passes (knitout or alphabet)
    virtual.VirtualMachine(program, Pace(...), faults=...) .advance(dt) -> [Event]
    growth.Twin().feed(event) -> [Verdict]                 events -> the grown Topology on every row done
    ayab: SLIP + CRC-8 + every AYAB v6 message;  ayab_host.AyabHost: the host protocol;  fake_firmware
"""
from .events import Event, Fault, MachineProfile, parse_fault
from .growth import Twin
from .program import Program, from_alphabet, from_knitout, load, load_file, load_named
from .virtual import Pace, VirtualMachine

__all__ = ["Event", "Fault", "MachineProfile", "parse_fault", "Twin", "Program", "from_alphabet", "from_knitout",
           "load", "load_file", "load_named", "Pace", "VirtualMachine"]
