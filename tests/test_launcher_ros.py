"""Integration: `knit up` starts two rclpy node processes that exchange a knit_interfaces/Status message.

Needs the sourced workspace (`source ros_ws/install/setup.bash`); the `ros` fixture fails otherwise.
"""
import re
import signal
from pathlib import Path

FIXTURES = Path(__file__).resolve().parent / 'fixtures'


def test_two_node_processes_exchange_a_status_message(ros, ros_domain, knit_up, tmp_path):
    scene = tmp_path / 'my_scene.yaml'
    scene.write_text('{}\n')
    k = knit_up(str(scene), '--graph', str(FIXTURES / 'talk_graph.yaml'),
                '--params-file', str(FIXTURES / 'talk_params.yaml'), '--duration', '60')
    received = k.wait_for(3, '[listener] received ', timeout=60.0)
    k.proc.send_signal(signal.SIGINT)
    rc, text = k.finish()
    assert rc == 0, text
    assert 'died' not in text, text

    fields = re.search(r'node=(\S+) message="(\S+) pid=(\d+)" source="([^"]*)" listener_pid=(\d+)', received[0])
    assert fields, received[0]
    node, greeting, talker_pid, source, listener_pid = fields.groups()
    assert node == 'talker'
    assert talker_pid != listener_pid  # the message crossed a process boundary
    assert greeting == 'hello-from-params'  # --params-file reached the node (node-named entry)
    assert source == str(scene)  # SCENE reached the node as parameter 'scene' (absolute path)
    generations = [int(re.search(r'generation=(\d+)', line).group(1)) for line in received]
    assert generations == sorted(generations) and len(set(generations)) == 3


def test_a_listener_on_another_domain_hears_nothing(ros, spare_ros_domain, knit_up):
    # A listener on another domain id must hear nothing: isolation is what keeps parallel runs apart.
    k = knit_up('--graph', str(FIXTURES / 'talk_graph.yaml'), '--only', 'talker', '--duration', '60')
    other = knit_up('--graph', str(FIXTURES / 'talk_graph.yaml'), '--only', 'listener', '--duration', '60',
                    ROS_DOMAIN_ID=str(spare_ros_domain))
    same = knit_up('--graph', str(FIXTURES / 'talk_graph.yaml'), '--only', 'listener', '--duration', '60')
    same.wait_for(3, '[listener] received ', timeout=60.0)
    for p in (k, other, same):
        p.proc.send_signal(signal.SIGINT)
    for p in (k, other, same):
        rc, text = p.finish()
        assert rc == 0, text
    assert not any('received' in line for line in other.seen), other.seen
