"""The Rerun view of a followed machine: a fault marks the stitch at its row and needle, on the moving fabric."""
import numpy as np
import rerun as rr

import knit_geometry as kg
from knit_bridge import rrd_build
from knit_interfaces.msg import MachineFault, RestState, YarnState
from knit_machine import program as P
from knit_machine.growth import Twin
from knit_machine.virtual import Pace, VirtualMachine
from knit_ros.msgconv import fill


def test_fault_marker_sits_on_the_faulty_stitch_and_follows_the_yarns(tmp_path, ros):
    vm = VirtualMachine(P.from_alphabet("g*10\n" * 6), Pace(1.0, 0.1))
    twin = Twin()
    while not vm.done:
        twin.feed_all(vm.advance(0.05))
    params = kg.GeometryParams()
    fields = kg.to_fields(kg.build_rest_state(twin.topology, params))
    rest = fill(RestState(), fields)
    rec = rr.RecordingStream(rrd_build.APP_ID)
    rec.save(str(tmp_path / "view.rrd"))
    log = rrd_build.SceneLogger(rec)
    log.log(rrd_build.TOPIC_REST, rest)
    fault = MachineFault(severity=MachineFault.WARNING, code="DROPPED_LOOP", message="test", row=3, pass_id=3,
                         bed=0, needle=7, has_needle=True)
    log.log("/knit/machine/fault", fault)
    (k, label), = log.machine.marks
    assert label == "DROPPED_LOOP r3 n7"
    assert rest.stitch_row[k] in (2, 3)
    centre = np.asarray(rest.bonding_points).reshape(-1, 4, 3)[k].mean(axis=0)
    assert abs(centre[0] - 7 * params.needle_pitch) < 0.5 * params.needle_pitch
    # on a yarn state moved by 1 cm the marker moves with the fabric
    pts = np.asarray(fields["yarns"]["points"]).reshape(-1, 3) + np.array([0.0, -0.01, 0.0])
    ys = YarnState(sim_time=1.0, rest_generation=rest.generation)
    fill(ys.yarns, {**fields["yarns"], "points": pts.ravel()})
    logged = []
    log.machine.rec = type("R", (), {"log": lambda self, path, x: logged.append((path, x))})()
    log.log(rrd_build.TOPIC_YARN, ys)
    (path, points), = [e for e in logged if e[0] == "/world/faults"]
    pos = np.asarray(points.as_component_batches()[0].as_arrow_array().to_pylist())[0]
    assert abs(pos[1] - (centre[1] - 0.01)) < 2 * params.course_spacing
    rec.flush()
