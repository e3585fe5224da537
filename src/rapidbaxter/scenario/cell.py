"""A scenario: the whole workcell of a demo, validated when it is made."""

from __future__ import annotations

from dataclasses import dataclass, field

from rapidbaxter.model import SIDES
from rapidbaxter.scenario.checks import validate
from rapidbaxter.scenario.parts import (
    BoxSpec,
    DecoySpec,
    ObstacleSpec,
    PieceSpec,
    RandomPieces,
    StripSpec,
    TableSpec,
)


@dataclass(frozen=True)
class Scenario:
    """A workcell. ``pieces`` is always resolved (random pieces already placed)."""

    name: str = "custom"
    table: TableSpec = field(default_factory=TableSpec)
    pieces: tuple[PieceSpec, ...] = ()
    boxes: tuple[BoxSpec, ...] = ()
    strip: StripSpec | None = None
    obstacles: tuple[ObstacleSpec, ...] = ()
    decoys: tuple[DecoySpec, ...] = ()
    arms: tuple[str, ...] = SIDES
    realism: str = "realistic"
    random: RandomPieces | None = None

    def __post_init__(self) -> None:
        validate(self)

    def table_to_base(self, x: float, y: float, z: float = 0.0) -> tuple[float, float, float]:
        """A table-frame point in the ``base`` (world) frame."""
        return (self.table.center_x + x, y, self.table.top_z + z)
