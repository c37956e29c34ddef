"""knit_ros.node.run: what the node was built with is frozen out of the garbage collector before it spins."""
import gc

import knit_ros.node as kn


def test_run_freezes_what_the_node_was_built_with_before_it_spins(monkeypatch):
    seen = {}

    class Node:
        def __init__(self):
            self.payload = [[] for _ in range(1000)]      # containers the collector tracks

        def destroy_node(self):
            seen["destroyed"] = True

    def spin(node):
        seen["frozen"] = gc.get_freeze_count()
        seen["collectable"] = any(x is node.payload for x in gc.get_objects())
        raise KeyboardInterrupt

    monkeypatch.setattr(kn.rclpy, "init", lambda args=None: None)
    monkeypatch.setattr(kn.rclpy, "spin", spin)
    monkeypatch.setattr(kn.rclpy, "try_shutdown", lambda: None)
    before = gc.get_freeze_count()
    try:
        assert kn.run(Node, []) == 0
    finally:
        gc.unfreeze()
    assert seen["frozen"] >= before + 1000 and not seen["collectable"] and seen["destroyed"]
