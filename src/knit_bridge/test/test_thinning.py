"""max_yarn_rate thins the yarn states the viewer/.rrd stores; size budgets refuse before drawing."""
import pytest

import synth
from knit_bridge import rrd_build, rrd_sinks


def _logger(**kw):
    rec = rrd_sinks.new_recording()
    rec.memory_recording()
    return rrd_build.SceneLogger(rec, **kw)


def test_max_yarn_rate_keeps_one_state_per_period_of_sim_time_and_every_reset():
    lg = _logger(max_yarn_rate=5.0)  # one per 0.2 s of simulated time
    times = [i / 30 for i in range(31)]  # 30 Hz for 1 s
    for t in times:
        lg.log('/knit/yarn_state', synth.yarn_state(2, 20, t))
    kept = lg.counts['/knit/yarn_state']
    assert kept == 6  # the states at 0, 0.2, 0.4, 0.6, 0.8 and 1.0 s
    assert lg.skipped == len(times) - kept and lg.frame == kept - 1
    lg.log('/knit/yarn_state', synth.yarn_state(2, 20, 0.0))  # a reset (time went back) is always stored
    assert lg.counts['/knit/yarn_state'] == kept + 1
    every = _logger()
    for t in times:
        every.log('/knit/yarn_state', synth.yarn_state(2, 20, t))
    assert every.counts['/knit/yarn_state'] == len(times) and every.skipped == 0
    with pytest.raises(ValueError, match='max_yarn_rate'):
        _logger(max_yarn_rate=-1.0)


def test_an_oversized_yarn_state_is_refused_naming_the_parameter():
    lg = _logger(limits={'max_control_points': 30}, node='rerun')
    with pytest.raises(rrd_build.InputLimitError, match='max_control_points') as e:
        lg.log('/knit/yarn_state', synth.yarn_state(2, 20, 0.0))  # 40 control points
    assert e.value.code == 'limit_exceeded' and '40 control points' in str(e.value)
    assert '/knit/yarn_state' not in lg.counts
