"""Scenario files: YAML in, a validated :class:`Scenario` out.

The file's shape is checked by pydantic (each section against its frozen dataclass:
unknown fields, missing fields, wrong types); its sense by :func:`validate`. Every
error names the offending field as a path (``pieces[1].marker``) and says how to put
it right.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, TypeAdapter, ValidationError

from rapidbaxter.errors import ScenarioError, UnknownName
from rapidbaxter.model import SIDES
from rapidbaxter.scenario.cell import Scenario
from rapidbaxter.scenario.layout import assign_markers, place_random
from rapidbaxter.scenario.parts import (
    BoxSpec,
    DecoySpec,
    ObstacleSpec,
    PieceSpec,
    RandomPieces,
    StripSpec,
    TableSpec,
)
from rapidbaxter.workpieces import COLOUR_NAMES, colour_of_marker


class _File(BaseModel):
    """A scenario file's top level (``pieces`` is checked by hand: a list of pieces,
    or a mapping with ``random`` and ``fixed``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "custom"
    table: TableSpec | None = None
    pieces: Any = None
    boxes: tuple[BoxSpec, ...] | None = None
    strip: StripSpec | None = None
    obstacles: tuple[ObstacleSpec, ...] | None = None
    decoys: tuple[DecoySpec, ...] | None = None
    arms: tuple[str, ...] = SIDES
    realism: str = "realistic"


class _Pieces(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    random: RandomPieces | None = None
    fixed: tuple[PieceSpec, ...] = ()


def _path(where: str, loc: Sequence[int | str]) -> str:
    out = where
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<root>"


def _fields(model: type, loc: Sequence[int | str]) -> tuple[type | None, dict[str, str]]:
    """The class at ``loc`` under ``model`` and its fields' types (as written)."""
    cls: type | None = model
    for part in loc:
        if isinstance(part, int) or cls is None:
            continue
        ann = _annotations(cls).get(part, "")
        cls = next((c for c in _SPECS if c.__name__ in ann), None)
    return cls, _annotations(cls) if cls is not None else {}


def _annotations(cls: type) -> dict[str, str]:
    if dataclasses.is_dataclass(cls):
        names = {f.name: str(f.type) for f in dataclasses.fields(cls)}
    elif issubclass(cls, BaseModel):
        names = {
            n: t.__name__ if isinstance(t := f.annotation, type) else str(t)
            for n, f in cls.model_fields.items()
        }
    else:
        return {}
    # As written in the file's terms: no module paths, no pydantic's strictness marker.
    return {
        n: re.sub(r"\b[\w.]+\.(\w+)", r"\1", t).replace("StrictInt", "int")
        for n, t in names.items()
    }


_SPECS = (TableSpec, PieceSpec, RandomPieces, BoxSpec, ObstacleSpec, DecoySpec, StripSpec)


def _checked(model: type, data: Any, where: str = "") -> Any:
    """``data`` validated as ``model``; the first error as a :class:`ScenarioError`."""
    try:
        return TypeAdapter(model).validate_python(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = list(err["loc"])
        kind = err["type"]
        if kind in ("extra_forbidden", "unexpected_keyword_argument"):
            _, fields = _fields(model, loc[:-1])
            raise ScenarioError(
                _path(where, loc), f"unknown field; expected one of: {', '.join(fields)}"
            ) from None
        if kind == "missing" and loc and isinstance(loc[-1], str):
            raise ScenarioError(_path(where, loc), "missing field") from None
        if len(loc) >= 2 and isinstance(loc[-1], int) and isinstance(loc[-2], str):
            _, fields = _fields(model, loc[:-2])
            if any(c.__name__ in fields.get(loc[-2], "") for c in _SPECS):  # a list of parts
                got = type(_value(data, loc)).__name__
                raise ScenarioError(_path(where, loc), f"expected a mapping, got {got}") from None
        # Reported at the field (an element of a tuple is its field's error).
        while loc and isinstance(loc[-1], int):
            loc.pop()
        _, fields = _fields(model, loc[:-1])
        field = loc[-1] if loc else ""
        if isinstance(field, str) and any(c.__name__ in fields.get(field, "") for c in _SPECS):
            got = type(_value(data, loc)).__name__
            raise ScenarioError(_path(where, loc), f"expected a mapping, got {got}") from None
        if isinstance(field, str) and field in fields:
            raise ScenarioError(
                _path(where, loc), f"expected {fields[field]}, got {_value(data, loc)!r}"
            ) from None
        got = type(err["input"]).__name__
        raise ScenarioError(_path(where, loc), f"expected a mapping, got {got}") from None


def _value(data: Any, loc: Sequence[int | str]) -> Any:
    for part in loc:
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def scenario_from_dict(
    data: Mapping[str, Any],
    *,
    seed: int | None = None,
    count: int | None = None,
    layout: str | None = None,
) -> Scenario:
    """Build and validate a scenario from parsed YAML. ``seed`` overrides the random
    seed, ``count`` the number of random pieces, ``layout`` the family they are placed
    by (``scenario.layout.LAYOUTS``)."""
    f: _File = _checked(_File, data)
    table = f.table or TableSpec()
    random: RandomPieces | None = None
    pieces_data = f.pieces if f.pieces is not None else []
    if isinstance(pieces_data, Mapping):
        section: _Pieces = _checked(_Pieces, pieces_data, "pieces")
        random, explicit = section.random, list(section.fixed)
    elif isinstance(pieces_data, list):
        explicit = [_checked(PieceSpec, p, f"pieces[{i}]") for i, p in enumerate(pieces_data)]
    else:
        raise ScenarioError("pieces", "expected a list of pieces or a mapping with 'random'")
    for i, p in enumerate(explicit):
        if p.color not in COLOUR_NAMES:
            raise ScenarioError(
                f"pieces[{i}].color", str(UnknownName("colour", p.color, COLOUR_NAMES))
            )
    if random is not None and seed is not None:
        random = dataclasses.replace(random, seed=seed)
    if count is not None:
        if random is None:
            raise ScenarioError(
                "pieces", "this scenario places its pieces by hand: there is no count to change"
            )
        random = dataclasses.replace(random, count=count)
    if layout is not None:
        if random is None:
            raise ScenarioError(
                "pieces", "this scenario places its pieces by hand: there is no layout to change"
            )
        random = dataclasses.replace(random, layout=layout)
    obstacles = f.obstacles or ()
    decoys = f.decoys or ()
    for i, dc in enumerate(decoys):
        if colour_of_marker(dc.marker) is not None or not 0 <= dc.marker < 100:
            raise ScenarioError(
                f"decoys[{i}].marker",
                f"{dc.marker} is a piece's id or outside DICT_4X4_100; use 60–99",
            )
    # Random pieces keep clear of the decoys as of obstacles (a label's footprint).
    clear = (*obstacles, *(ObstacleSpec(dc.x, dc.y, dc.yaw, (0.03, 0.03, 0.001)) for dc in decoys))
    # Where each colour goes (for the layouts that put pieces away from it).
    destinations = {b.color: b.y for b in f.boxes or ()}
    if f.strip is not None:
        destinations.update(dict.fromkeys(f.strip.colors, f.strip.y))
    pieces = (
        place_random(random, table, f.arms, explicit, clear, destinations)
        if random is not None
        else assign_markers(explicit)
    )
    return Scenario(
        name=f.name,
        table=table,
        pieces=pieces,
        boxes=f.boxes or (),
        strip=f.strip,
        obstacles=obstacles,
        decoys=decoys,
        arms=f.arms,
        realism=f.realism,
        random=random,
    )


def builtin_scenario_dir() -> Path:
    """Where the shipped scenarios are: inside the wheel, or ``scenarios/`` of a checkout."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "scenarios", here.parent.parent / "scenarios"):
        if candidate.is_dir():
            return candidate
    raise ScenarioError("scenario", "the shipped scenarios were not found with the package")


def builtin_scenarios() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in builtin_scenario_dir().glob("*.yaml")))


def load_scenario(
    path_or_name: str | Path,
    *,
    seed: int | None = None,
    pieces: int | None = None,
    layout: str | None = None,
) -> Scenario:
    """Load a scenario from a YAML file, or a shipped one by name (``rainbow``);
    ``seed``, ``pieces`` and ``layout`` override its random pieces'."""
    path = Path(path_or_name)
    if not path.suffix and not path.exists():
        path = builtin_scenario_dir() / f"{path_or_name}.yaml"
        if not path.is_file():
            raise ScenarioError(
                "scenario",
                f"no scenario file '{path_or_name}'; shipped ones: {', '.join(builtin_scenarios())}",
            )
    if not path.is_file():
        raise ScenarioError("scenario", f"no such file: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError("scenario", f"{path} is not valid YAML: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ScenarioError("<root>", f"expected a mapping, got {type(data).__name__}")
    data = dict(data)
    data.setdefault("name", path.stem)
    return scenario_from_dict(data, seed=seed, count=pieces, layout=layout)
