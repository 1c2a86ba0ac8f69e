"""Open-loop playback: the probes a recording made, in its order (a policy cannot choose
actions on a recording; ``bctoolkit run`` selects this policy for ``rosbag``/``replay``)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from bctoolkit.core.config import PluginConfig
from bctoolkit.core.errors import NotAvailableError
from bctoolkit.core.interfaces import Policy
from bctoolkit.core.registry import register

__all__ = ["RecordedPolicy", "recorded_actions"]


def recorded_actions(path) -> list:
    """The probe actions of a ROS 2 bag or an HDF5 recording, in recorded order."""
    from bctoolkit.sim.rosbag import bag_actions, is_bag

    if is_bag(path):
        return bag_actions(path)
    from bctoolkit.sim.replay import read_recording

    return [obs.action for kind, obs in read_recording(path)["events"] if kind == "probe"]


@register("policy", "recorded")
class RecordedPolicy(Policy):
    """The recording's probes in recorded order (open-loop playback of a bag or recording)."""

    class Config(PluginConfig):
        kind: Literal["recorded"] = "recorded"
        path: str = Field(..., description="the bag or HDF5 recording the world plays back")

    def __init__(self, cfg, task=None):
        self.cfg = cfg
        self.actions = recorded_actions(cfg.path)
        self.next = 0

    def candidates(self, belief) -> list:
        """A_dip of a recording: the one probe it made next."""
        return self.actions[self.next: self.next + 1]

    def select(self, belief, candidates, rng):
        if self.next >= len(self.actions):
            raise NotAvailableError(
                f"recorded policy: all {len(self.actions)} probes of {self.cfg.path} were "
                f"used; set budget.probes <= {len(self.actions)}")
        self.next += 1
        return self.actions[self.next - 1]
