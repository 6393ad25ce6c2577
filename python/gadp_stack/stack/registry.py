"""The stack's nodes, in start order: the one list the launch profile, the supervisor and
`python -m gadp_stack.stack NODE` derive theirs from. Adding a node is one module with a `Node`
subclass plus one line here.

Classes are named by import path, not imported: this module is read by the profile and the
supervisor, which must not load torch or MuJoCo (the node modules do), and it imports nothing
of the stack, so the node modules (which import the profile through `Node`) form no cycle."""

from __future__ import annotations

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class NodeEntry:
    name: str
    target: str  # "module:Class", a subclass of gadp_stack.stack.node.Node
    critical: bool = False  # its failure stops the stack, and a profile may not disable it

    def load(self) -> type:
        module, _, cls = self.target.partition(":")
        return getattr(importlib.import_module(module), cls)


# Start order: the recorder early, the arm before the controller (which asks it for the mounted
# gripper).
NODES = (
    NodeEntry("recorder", "gadp_stack.stack.recorder_node:RecorderNode"),
    NodeEntry("sim", "gadp_stack.stack.sim_node:SimNode", critical=True),
    NodeEntry("controller", "gadp_stack.stack.controller_node:ControllerNode", critical=True),
    NodeEntry("perception", "gadp_stack.stack.perception_node:PerceptionNode"),
    NodeEntry("policy", "gadp_stack.stack.policy_node:PolicyNode"),
)
BY_NAME = {e.name: e for e in NODES}
NODE_NAMES = tuple(BY_NAME)
CRITICAL = tuple(e.name for e in NODES if e.critical)
