"""Key expressions of one stack, all under `gadp/<namespace>/` (README: bus section)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Keys:
    namespace: str

    def _k(self, rest: str) -> str:
        return f"gadp/{self.namespace}/{rest}"

    @property
    def all(self) -> str:
        return self._k("**")

    @property
    def robot_state(self) -> str:
        return self._k("sim/state")

    @property
    def frame(self) -> str:
        return self._k("sim/frame")

    @property
    def episode_start(self) -> str:
        """Queryable of the sim: resets the cell for an EpisodeRequest."""
        return self._k("sim/episode/start")

    @property
    def episode_end(self) -> str:
        return self._k("sim/episode/end")

    @property
    def sim_gripper(self) -> str:
        """Queryable of the sim: no payload reads the mounted profile, a GripperRequest swaps it."""
        return self._k("sim/gripper")

    @property
    def observation(self) -> str:
        return self._k("perception/observation")

    @property
    def chunk(self) -> str:
        return self._k("policy/chunk")

    @property
    def command(self) -> str:
        return self._k("controller/cmd")

    @property
    def controller_status(self) -> str:
        return self._k("controller/status")

    @property
    def gripper_mounted(self) -> str:
        return self._k("gripper/mounted")

    @property
    def gripper_set(self) -> str:
        """Queryable of the controller: a GripperRequest hot-swaps the gripper at a chunk boundary."""
        return self._k("gripper/set")

    @property
    def obstacles_set(self) -> str:
        """Queryable of the controller: an ObstacleRequest adds, removes or clears run-time obstacles."""
        return self._k("obstacles/set")

    @property
    def obstacles(self) -> str:
        """The run-time obstacles the controller holds (`Obstacles`)."""
        return self._k("obstacles/held")

    def heartbeat(self, node: str) -> str:
        return self._k(f"health/{node}")

    def alive(self, node: str) -> str:
        """Liveliness token of a node."""
        return self._k(f"alive/{node}")

    @property
    def alive_all(self) -> str:
        return self._k("alive/*")
