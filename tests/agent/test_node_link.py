"""The agent's link to the center: live while it answers, buffered while it is gone, flushed in order after."""

from __future__ import annotations

import numpy as np

from agent.drivers.sim import SimDriver
from agent.node import AgentNode
from agent.params import AgentParams
from center.core.robots import SeqWindow
from protocol import LidarScan, MissionSummary, Pose2D, RobotSummary, decode_scan, encode, keys
from protocol.transport import InMemoryBus
from sim_agents.params import SimParams


class FakeCenter:
    """Just enough of a center: a liveliness token, a state queryable acknowledging scans, a scan inbox."""

    def __init__(self, bus: InMemoryBus) -> None:
        self.endpoint = bus.endpoint()
        self.seqs: list[int] = []
        self.endpoint.subscribe(keys.all_robots("m", "scan"), lambda _k, p: self.seqs.append(decode_scan(p).seq))
        self.endpoint.declare_queryable(keys.center_state("m"), self._state)
        self.endpoint.declare_liveliness(keys.center_alive("m"))

    def _state(self, _key: str) -> bytes:
        window = SeqWindow()  # the center's own bookkeeping: it acknowledges what has no gap below it
        for seq in self.seqs:
            window.add(seq)
        acked = window.contiguous if window.count else -1
        return encode(MissionSummary(mission_id="m", state="running", sim_time=0.0, robots=[
            RobotSummary(id="r0", path_revision=0, tasks_total=0, tasks_done=0, scan_seq=acked,
                         scan_seq_max=window.highest)]))

    def stop(self) -> None:
        self.endpoint.close()


def _scan(seq: int) -> LidarScan:
    return LidarScan(mission_id="m", robot_id="r0", seq=seq, sim_time=float(seq), pose=Pose2D(x=1, y=1, theta=0),
                     angles=np.zeros(8, np.float32), ranges=np.ones(8, np.float32), max_range=5.0)


def test_scans_wait_for_the_center_and_arrive_in_order(two_rooms) -> None:
    bus = InMemoryBus()
    center = FakeCenter(bus)
    node = AgentNode("m", "r0", SimDriver(two_rooms, (0.8, 4.2, 0.0), SimParams(), seed=1), bus.endpoint(),
                     AgentParams(flush_rate_hz=10.0))
    node.start()
    t = 0.0

    def step(n: int = 1) -> None:
        nonlocal t
        for _ in range(n):
            t += 0.1
            node.step(t, 0.1)

    step()
    assert node.online
    for seq in (1, 2, 3):
        node.core.send("scan", _scan(seq))
    assert center.seqs == [1, 2, 3]

    center.stop()  # the center dies: its token goes
    step()
    assert not node.online
    for seq in (4, 5, 6, 7, 8):
        node.core.send("scan", _scan(seq))
    assert center.seqs == [1, 2, 3] and len(node.buffer) == 8  # with the 3 never acknowledged

    center = FakeCenter(bus)  # a new center that has 1..3 (it replayed its store)
    center.seqs = [1, 2, 3]
    step()
    assert node.online and node.link.reconnects == 1
    node.core.send("scan", _scan(9))  # live scans queue behind the buffered ones
    step(20)
    assert center.seqs == [1, 2, 3, 4, 5, 6, 7, 8, 9]
    assert len(node.buffer) == 0 and node.link.flushed == 6 and node.buffer.dropped == 0
    node.close()


def _resending_node(two_rooms) -> tuple[FakeCenter, AgentNode]:
    """A started agent that asks for acks every second and re-sends after two, one step in."""
    bus = InMemoryBus()
    center = FakeCenter(bus)
    node = AgentNode("m", "r0", SimDriver(two_rooms, (0.8, 4.2, 0.0), SimParams(), seed=1), bus.endpoint(),
                     AgentParams(ack_period_s=1.0, resend_after_s=2.0))
    node.start()
    node.step(0.1, 0.1)
    return center, node


def test_unacknowledged_scans_are_sent_again_after_a_silent_loss(two_rooms) -> None:
    """Scans that vanished on the way (the center took nothing since) go out again; duplicates are harmless."""
    center, node = _resending_node(two_rooms)
    node.core.send("scan", _scan(1))
    center.seqs.clear()  # lost on the way
    for i in range(2, 60):
        node.step(i * 0.1, 0.1)
    assert node.link.resent >= 1 and 1 in center.seqs
    node.close()


def test_a_scan_lost_between_two_that_arrived_is_sent_again(two_rooms) -> None:
    """The acknowledgement covers only what has no gap below it: later scans arriving must not make the
    agent forget one that vanished on the way (a frozen center's link closed with it in the queue)."""
    center, node = _resending_node(two_rooms)
    for seq in (1, 2, 3, 4):
        node.core.send("scan", _scan(seq))
    center.seqs.remove(2)  # lost on the way; 3 and 4 arrived
    for i in range(2, 60):
        node.step(i * 0.1, 0.1)
    assert 2 in center.seqs and node.link.resent >= 1
    node.close()
