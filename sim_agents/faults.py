"""Faults injected into lockstep missions: kill an agent, cut one off the network, stop and resume the center.

Everything stays deterministic (same seed, same faults at the same steps => the same mission). The
distributed counterparts are real: SIGKILL of processes, ``asyncscan center --resume``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from agent.node import AgentNode
from center.core.mission import MissionCore
from center.core.planner import ExplorationPlanner
from center.persistence import MissionRecorder, MissionStore, ResumeReport, resume_mission
from center.service import CenterService
from protocol.transport import Closeable, Handler, LivelinessHandler, QueryHandler, Transport, key_matches

from .lockstep import LockstepWorld


class CuttableTransport:
    """A transport that can be cut off from the rest of the bus and reconnected, as a network partition.

    While cut nothing goes out or comes in, queries get no answer, the others see this endpoint's
    liveliness tokens go away and it sees theirs go away; ``heal`` reverses all of it.
    """

    def __init__(self, inner: Any) -> None:
        self.inner = inner  # an InMemoryTransport (its bus tells the others about our tokens)
        self.is_cut = False
        self.dropped_out = 0
        self.dropped_in = 0
        self._tokens: list[str] = []
        self._remote: dict[str, bool] = {}
        self._live: list[tuple[str, LivelinessHandler]] = []

    def publish(self, key: str, payload: bytes) -> None:
        if self.is_cut:
            self.dropped_out += 1
            return
        self.inner.publish(key, payload)

    def subscribe(self, key_expr: str, handler: Handler) -> Closeable:
        def gated(key: str, payload: bytes) -> None:
            if self.is_cut:
                self.dropped_in += 1
            else:
                handler(key, payload)

        return self.inner.subscribe(key_expr, gated)

    def declare_liveliness(self, key: str) -> Closeable:
        self._tokens.append(key)
        return self.inner.declare_liveliness(key)

    def subscribe_liveliness(self, key_expr: str, handler: LivelinessHandler) -> Closeable:
        def tracked(key: str, alive: bool) -> None:
            self._remote[key] = alive
            if not self.is_cut:
                handler(key, alive)

        self._live.append((key_expr, handler))
        return self.inner.subscribe_liveliness(key_expr, tracked)

    def declare_queryable(self, key: str, handler: QueryHandler) -> Closeable:
        return self.inner.declare_queryable(key, lambda k: None if self.is_cut else handler(k))

    def query(self, key: str, timeout_s: float = 2.0) -> list[bytes]:
        return [] if self.is_cut else self.inner.query(key, timeout_s)

    def close(self) -> None:
        self.inner.close()

    def _tell(self, alive: bool) -> None:
        for key in self._tokens:
            self.inner.bus._notify_liveliness(key, alive=alive)
        for expr, handler in self._live:
            for key, present in self._remote.items():
                if present and key_matches(expr, key):
                    handler(key, alive)

    def cut(self) -> None:
        if not self.is_cut:
            self.is_cut = True
            self._tell(False)

    def heal(self) -> None:
        if self.is_cut:
            self.is_cut = False
            self._tell(True)


def cuttable_agents(robot_ids: set[str]) -> Any:
    """A ``build_lockstep(agent_transport=...)`` hook giving these robots a ``CuttableTransport``."""

    def wrap(robot_id: str, transport: Transport) -> Transport:
        return CuttableTransport(transport) if robot_id in robot_ids else transport

    return wrap


def node_of(world: LockstepWorld, robot_id: str) -> AgentNode:
    return next(n for n in world.nodes if n.robot_id == robot_id)


def kill_agent(world: LockstepWorld, robot_id: str) -> AgentNode:
    """The agent process dies: its token goes, it sends nothing more; its body stays where it stopped."""
    node = node_of(world, robot_id)
    node.driver.stop()
    node.close()
    world.nodes.remove(node)
    return node


def step_agents_only(world: LockstepWorld, n: int = 1) -> None:
    """Steps of the mission while the center is down: the agents and their bodies go on."""
    world.step(n, center=False)


def record_center(world: LockstepWorld, directory: Path) -> MissionStore:
    """Give the world's center a mission store (as ``asyncscan center`` has), before the mission starts."""
    store = MissionStore(directory)
    store.put_meta("params", world.core.params.to_dict())
    store.commit()
    world.service.recorder = MissionRecorder(store, world.core)
    return store


def stop_center(world: LockstepWorld) -> int:
    """The center process dies (after its last commit): its token and queryable go. Returns stored scans."""
    world.service.close()
    recorder = world.service.recorder
    if recorder is None:
        return 0
    recorder.close()
    count = recorder.store.scan_count()
    recorder.store.close()
    return count


def resume_center(world: LockstepWorld, directory: Path) -> ResumeReport:
    """``asyncscan center --resume``: a new core built from the same parameters, rebuilt from the store."""
    old = world.core
    core = MissionCore(old.params, planner=ExplorationPlanner(old.params, old.planner.exploration), events=old.events,
                       reconstruction=dataclasses.asdict(old.objects.recon_params))
    core.evaluator, core.object_truth, core.object_categories = old.evaluator, old.object_truth, old.object_categories
    store = MissionStore(directory)
    report = resume_mission(core, store, world.clock.now())
    service = CenterService(core, world.bus.endpoint(), world.clock.now, MissionRecorder(store, core))
    service.path_listeners.append(world.paths.append)
    service.start()
    world.core, world.service = core, service
    return report
