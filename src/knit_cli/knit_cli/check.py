"""``knit check PROGRAM...``: what the twin will do with a pattern, without running the graph.

For each knitout (.k) or alphabet (.knit) program: the machine profile it is checked on; rows, loops,
transfers and needles; the machine settings it carries; every warning and the error (file:line:column);
the rest state it would build (control points, bindings; counted exactly, nothing is built) and the
simulation it would need (degrees of freedom, and an *estimate* of the time per step from a stated scaling
law). Exit status 0 when every program imports, 1 otherwise (2 for usage errors).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

# Scaling laws of the simulation cost (estimates, not measurements of the program), fitted by `knit bench perf`
# (docs/bench/perf.md, 5x5 ... 70x70 jersey at the default scene's settings, dt 0.05 s): a step's wall time grows
# as DoFs^0.95 from 93 ms at 9,780 DoFs (the default scene's size); the first step, which factors the step matrix,
# as DoFs^1.2 from 2.4 s (1.19 as fitted with 100x100's failed factorization, 1.21 without it). Past about 200k
# DoFs the factorization is out of SuperLU's reach (100x100 jersey).
REF_DOFS = 9_780
REF_STEP_S = 0.093
EXPONENT = 0.95
REF_FIRST_S = 2.4
FIRST_EXPONENT = 1.2
REF_DT = 0.05


def add_arguments(p: argparse.ArgumentParser) -> None:
    import knit_topology as kt
    import knit_geometry as kg

    p.add_argument("programs", nargs="+", metavar="PROGRAM", help="knitout (.k) or alphabet (.knit) file")
    p.add_argument("--machine", default="", help="machine profile (name, alias or YAML path); default: the "
                   "program's ;;Machine: / @machine header, else legacy. Shipped: "
                   + ", ".join(kt.profiles.names()))
    p.add_argument("--format", choices=("alphabet", "knitout"), help="default: from the extension / first line")
    p.add_argument("--yarn-mode", choices=("continuous", "per_row"), default="continuous",
                   help="rest-state yarn mode for the estimate (default continuous)")
    p.add_argument("--json", action="store_true", help="one JSON object per program")
    for name, value in kt.DEFAULT_LIMITS.items():
        p.add_argument("--" + name.replace("_", "-"), type=int, default=None, metavar="N",
                       help=f"pattern budget (default {value:,})")
    for name, value in kg.REST_LIMITS.items():
        p.add_argument("--" + name.replace("_", "-"), type=int, default=None, metavar="N",
                       help=f"rest-state budget (default {value:,}; 0 = off)")


def check(path: str, args) -> dict:
    import knit_topology as kt
    import knit_geometry as kg

    lim = {k: getattr(args, k) for k in kt.DEFAULT_LIMITS if getattr(args, k) is not None}
    rest_lim = {k: getattr(args, k) for k in kg.REST_LIMITS if getattr(args, k) is not None}
    out: dict = {"program": path, "ok": False}
    t0 = time.perf_counter()
    try:
        topo = kt.load_file(path, format=args.format, machine=args.machine or "", **lim)
    except kt.PatternError as e:
        out.update(error=str(e), error_code=e.code, limit=getattr(e, "limit", "") or None,
                   parse_s=round(time.perf_counter() - t0, 3))
        return out
    except TypeError as e:
        out.update(error=str(e), error_code="usage")
        return out
    out["parse_s"] = round(time.perf_counter() - t0, 3)
    kinds = {"knit": 0, "tuck": 0, "split": 0}
    beds = {"front": 0, "back": 0}
    for l in topo.loops:
        kinds[l.kind.name.lower()] += 1
        beds[l.bed.name.lower()] += 1
    st = topo.stats
    out.update(
        format=topo.format, machine=topo.profile, rows=len(topo.rows), loops=len(topo.loops), loop_kinds=kinds,
        loop_beds=beds, transfers=len(topo.transfers), transfer_ops=st.get("transfer_ops", 0),
        loops_moved=st.get("loop_moves", 0), max_stack=st.get("max_stack", 0),
        needles=[topo.min_needle, topo.min_needle + topo.needle_count - 1],
        racking=sorted({r.racking for r in topo.rows} | {x.racking for x in topo.transfers}),
        settings=topo.header.get("settings", ""), warnings=[str(w) for w in topo.warnings],
        warning_codes=[w.code for w in topo.warnings])
    try:
        params = kg.GeometryParams(yarn_mode=args.yarn_mode)
        est = kg.estimate(topo, params)
        out["rest_state"] = {k: est[k] for k in ("yarns", "control_points", "constraints", "springs",
                                                 "binding_entries", "relaxed", "relax_samples")}
        try:
            kg.budget.check(est, rest_lim)
            out["rest_state"]["within_limits"] = True
        except kg.RestStateLimitError as e:
            out["rest_state"]["within_limits"] = False
            out["rest_state"]["limit_error"] = str(e)
        dofs = est["dofs"]
        step = REF_STEP_S * (dofs / REF_DOFS) ** EXPONENT
        first = REF_FIRST_S * (dofs / REF_DOFS) ** FIRST_EXPONENT
        out["simulation"] = {"dofs": dofs, "estimated_step_s": float(f"{step:.3g}"),
                             "estimated_first_step_s": float(f"{first:.3g}"),
                             "estimated_real_time_factor": float(f"{REF_DT / step:.3g}") if step else None,
                             "scaling_law": f"step ~ {REF_STEP_S * 1e3:.0f} ms x (DoFs / {REF_DOFS:,})^{EXPONENT}, "
                                            f"first step ~ {REF_FIRST_S:g} s x (DoFs / {REF_DOFS:,})^"
                                            f"{FIRST_EXPONENT} (knit bench perf, default scene settings, dt "
                                            f"{REF_DT} s)"}
    except kg.GeometryError as e:
        out["rest_state"] = {"error": str(e)}
    out["ok"] = True
    return out


def render(r: dict) -> str:
    lines = [f"{r['program']}:"]
    if not r["ok"]:
        lines.append(f"  error: {r['error']}")
        return "\n".join(lines)
    k, b = r["loop_kinds"], r["loop_beds"]
    lines.append(f"  {r['format']} on machine profile {r['machine']!r}; parsed in {r['parse_s']:.2f} s")
    lines.append(f"  rows {r['rows']:,}; loops {r['loops']:,} ({k['knit']:,} knit, {k['tuck']:,} tuck, "
                 f"{k['split']:,} split; {b['front']:,} front, {b['back']:,} back)")
    lines.append(f"  transfers {r['transfers']:,} moving {r['loops_moved']:,} loops ({r['transfer_ops']:,} transfer "
                 f"operations); needles {r['needles'][0]}..{r['needles'][1]}; racking "
                 f"{', '.join(f'{x:g}' for x in r['racking'])}; most loops on one needle {r['max_stack']}")
    if r["settings"]:
        lines.append(f"  settings carried as metadata: {r['settings']}")
    lines.append(f"  warnings: {len(r['warnings'])}")
    lines += [f"    {w}" for w in r["warnings"]]
    rs = r.get("rest_state", {})
    if "error" in rs:
        lines.append(f"  rest state: cannot be built: {rs['error']}")
    elif rs:
        lines.append(f"  rest state (counted, not built): {rs['yarns']:,} yarn(s), {rs['control_points']:,} control "
                     f"points, {rs['constraints']:,} binding constraints, {rs['springs']:,} orientation springs; "
                     + (f"clearance relaxation over {rs['relax_samples']:,} samples" if rs["relaxed"]
                        else "no clearance relaxation (plain layout)"))
        if not rs["within_limits"]:
            lines.append(f"    over budget: {rs['limit_error']}")
        s = r["simulation"]
        lines.append(f"  simulation: {s['dofs']:,} DoFs; estimated {s['estimated_step_s'] * 1e3:.3g} ms per step "
                     f"(~{s['estimated_real_time_factor']:g}x real time at dt {REF_DT} s), first step "
                     f"{s['estimated_first_step_s']:g} s -- an estimate: {s['scaling_law']}")
    return "\n".join(lines)


def run(args) -> int:
    status = 0
    for path in args.programs:
        r = check(path, args)
        print(json.dumps(r) if args.json else render(r), flush=True)
        status |= 0 if r["ok"] else 1
    return status


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="knit check", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    return run(p.parse_args(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
