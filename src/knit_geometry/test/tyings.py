"""Topologies used by the tests: the shipped named tyings of knit_topology (alphabet and knitout
twins), plus a few hand-written alphabet variants (1x1 cable, tucks every other needle)."""
import knit_topology as kt

EXTRA = {
    "cable1x1": "\n".join(["g" * 8] * 2 + ["--tt----", "R1 ---T----", "R-2 --T-----", "R1 " + "g" * 8]
                          + ["g" * 8] * 3),
    "tuck_alt": "\n".join(["g" * 8, "gv" * 4] * 4),
    "rib1x1_wide": "\n".join(["ge" * 6] * 6),
}

# Smallest centre-line clearance (in yarn radii) the tests demand: the layout gives >= 2.19 for
# plain tyings, the clearance relaxation brings the others to 2.05 (see README).
CLEARANCE_MIN = {}
CLEARANCE_DEFAULT = 2.0


def names():
    out = list(kt.named_tyings())
    out += [n + ".k" for n in kt.named_tyings("knitout")]
    out += sorted(EXTRA)
    return out


def load(name):
    if name in EXTRA:
        return kt.parse_alphabet(EXTRA[name], source=name)
    return kt.load_named(name)


def clearance_min(name):
    return CLEARANCE_MIN.get(name.split(".")[0], CLEARANCE_DEFAULT)
