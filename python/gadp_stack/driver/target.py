"""Which class a driver process runs: `module:Class` (importable) or `path/to/file.py:Class`, a
subclass of `Node` named `sim` (its keys are `sim/...`, its profile section `processes.sim`)."""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

from gadp_stack.stack.node import Node

DRIVER_NODE_NAME = "sim"


class DriverTargetError(ValueError):
    """A `--driver` that does not name a driver class (names the value and why)."""


def _module(name: str, target: str):
    if name.endswith(".py"):
        path = Path(name)
        if not path.is_file():
            raise DriverTargetError(f"--driver {target}: no such file {name}")
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    try:
        return importlib.import_module(name)
    except ImportError as e:
        raise DriverTargetError(f"--driver {target}: cannot import the module: {e}") from e


def load_driver_class(target: str) -> type[Node]:
    module_name, sep, class_name = target.rpartition(":")
    if not sep or not module_name or not class_name:
        raise DriverTargetError(f"--driver {target!r}: expected module:Class or path/to/file.py:Class")
    cls = getattr(_module(module_name, target), class_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Node)):
        raise DriverTargetError(
            f"--driver {target}: {class_name} is not a subclass of gadp_stack.stack.node.Node"
        )
    if cls.name != DRIVER_NODE_NAME:
        raise DriverTargetError(
            f"--driver {target}: its node name is {cls.name!r}; a driver's is {DRIVER_NODE_NAME!r} "
            f"(its keys are {DRIVER_NODE_NAME}/..., its profile section processes.{DRIVER_NODE_NAME})"
        )
    return cls
