"""The declarations table of a spec being checked: one entry per declared name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...errors import SpecError
from ..source import Span


@dataclass
class Decl:
    kind: str  # "const" "param" "flag" "robot" "object" "frame" "chain" "index" "synergy"
    # "output" "group"
    node: Any
    span: Span
    value: Any = None  # checked meaning, filled when the statement checks out


KIND_WORDS = {
    "const": "a constant", "param": "a runtime parameter", "flag": "a flag",
    "robot": "a robot", "object": "an object", "frame": "a frame", "chain": "a chain",
    "index": "an index", "synergy": "a synergy", "output": "an output", "group": "a joint group",
    "joint": "a joint", "constraint": "a constraint", "phase": "a phase",
    "monitor": "a monitor", "import": "an imported spec", "sensor": "a sensor",
}


class Quiet(SpecError):
    """A statement depends on one that already failed: skip it without a new message."""

    kind = "quiet"

    def __init__(self) -> None:
        super().__init__("", Span(1, 1, 1, 1))
