"""Named cost models (contract section 2): the presets, a registry, and how users add their own.

Every verdict of the suite is made under one cost model; this registry makes the model an
axis of the benchmark, chosen by name and parameters (``bench.run --cost-model energy --cost
mu=0.3``), as planners are. The presets:

- ``paper``: the paper's model and the default, :class:`terrain.cost.PaperCost`;
- ``distance``: the paper model with ``w_energy = 0`` (3-D distance only, same slope limit);
- ``energy``: the paper model with ``w_distance = 0`` (slope energy only);
- ``passage-energy``: :class:`PassageEnergyCost`, ``s + weight * max(0, dh)``, the climb-penalised
  distance of PASSAGE-style energy-aware planners, with no rolling resistance;
- ``passage-v1-energy``: the same with PASSAGE v1.0's weight, 1125.3;
- ``passage-v1-slope-uphill``: :class:`PassageSlopeUphillCost`, ``s * (1 + weight * max(0, dh) /
  (h_max - h_min))`` with PASSAGE v1.0's weight 8886.2;
- ``passage-v1-elevation``: :class:`PassageElevationCost`, ``s * (1 + weight * (h_v - h_min) /
  (h_max - h_min))`` with PASSAGE v1.0's weight 62.4.

The two relief-normalised models read the map (its lowest and highest elevation, the height ``h_v``
of the cell moved to); on a flat map (``h_max == h_min``) they price nothing and raise a one-line
:class:`~terrain.cost.CostModelError`.

Every preset has a compiled kernel (:meth:`terrain.cost.CostModel.kernel`); a plug-in model has
none unless it defines one, and is then priced map by map (``--describe-cost`` says which).

A user's model (imported with ``bench.run --plugin mypackage.mycost``)::

    from dataclasses import dataclass, field
    from terrain.cost import CostModel
    from terrain.cost_models import register_cost_model

    @register_cost_model("mine")
    @dataclass(frozen=True, kw_only=True)
    class MyCost(CostModel):
        \"\"\"What it prices, in one line.\"\"\"

        name: str = "mine"
        penalty: float = field(default=2.0, metadata={"doc": "what it means"})

        def price(self, d_xy, dh, distance): ...   # energy term, cost
        def lower_bound(self, terrain, goal): ...   # consistent, or A* is no longer exact

``tests/test_cost_models.py`` shows how to check that a lower bound is consistent: A* must
equal the exact optimum on random maps.
"""

from __future__ import annotations

import abc
import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from terrain.cost import (
    KIND_PASSAGE,
    KIND_PASSAGE_ELEVATION,
    KIND_PASSAGE_SLOPE,
    CostModel,
    CostModelError,
    MoveKernel,
    PaperCost,
    octile_and_climb,
)
from terrain.maps import TerrainMap
from terrain.moves import Cell

DEFAULT_COST_MODEL = "paper"

PASSAGE_V1_ENERGY_WEIGHT = 1125.3
"""PASSAGE v1.0's weight of its energy objective ``d + w * max(0, dh)`` (its
``docs/generation/cost-models.md``): the ``passage-v1-energy`` preset, so this suite's numbers can
stand beside PASSAGE's."""

PASSAGE_V1_SLOPE_UPHILL_WEIGHT = 8886.2
"""PASSAGE v1.0's weight of its slope-uphill objective ``d * (1 + w * max(0, dh) / (h_max - h_min))``
(the same document): the ``passage-v1-slope-uphill`` preset."""

PASSAGE_V1_ELEVATION_WEIGHT = 62.4
"""PASSAGE v1.0's weight of its elevation objective ``d * (1 + w * (h_v - h_min) / (h_max - h_min))``
(the same document): the ``passage-v1-elevation`` preset."""


@dataclass(frozen=True, kw_only=True)
class PassageEnergyCost(CostModel):
    """``s + weight * max(0, dh)``: 3-D distance plus a price per metre of climb, no rolling resistance.

    The reported energy term is ``weight * max(0, dh)``, in the units of the cost. With
    ``weight = mass * g / 1000`` it prices a climb as the paper model's vehicle does (9.81 for
    1000 kg), but it never pays for flat ground; the default 1 makes a metre of climb cost a
    metre of travel.
    """

    name: str = "passage-energy"
    weight: float = field(default=1.0, metadata={"doc": "cost of a metre of climb, in metres of travel"})

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.weight >= 0:
            self.reject("weight", "must be >= 0")

    def price(self, d_xy: np.ndarray, dh: np.ndarray, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        climb = self.weight * np.maximum(0.0, dh)
        return climb, distance + climb

    def lower_bound(self, terrain: TerrainMap, goal: Cell) -> np.ndarray:
        """``sqrt(L^2 + dz^2) + weight * max(0, dz)``: a path's 3-D length is at least the
        straight line's, and its climbs at least the net climb (both subadditive: consistent)."""
        octile, dz = octile_and_climb(terrain, goal)
        return np.hypot(octile, dz) + self.weight * np.maximum(0.0, dz)

    def kernel(self) -> MoveKernel | None:
        """The PASSAGE kind: slope limit and ``weight``."""
        if not self.inherits(PassageEnergyCost):
            return None
        return MoveKernel(KIND_PASSAGE, (*self.slope_coef, self.weight))


@dataclass(frozen=True, kw_only=True)
class PassageReliefCost(CostModel):
    """PASSAGE v1.0's relief-normalised objectives: ``s * (1 + weight * x / (h_max - h_min))``.

    ``s`` is the move's 3-D length (the convention of ``passage-energy``, whose PASSAGE ``d`` is
    this suite's 3-D distance), ``h_min`` and ``h_max`` the map's lowest and highest elevation and
    ``x`` the subclass's :meth:`excess`. The map's ``weight / (h_max - h_min)`` is computed once
    (:meth:`scale`), so the vectorised pricing and the compiled kernel multiply by the same number.
    The reported energy term is ``s * scale * x``, the cost ``s`` plus it. Every move costs at
    least its 3-D length, so the lower bound is the 3-D distance bound, plus what
    :meth:`climb_bound` can prove of the net climb (consistent). A flat map
    (``h_max == h_min``) has no relief to divide by: a one-line :class:`CostModelError`.
    """

    map_dependent: ClassVar[bool] = True
    kind: ClassVar[int]
    weight: float = field(default=1.0, metadata={"doc": "weight of the relief-normalised term"})

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.weight >= 0:
            self.reject("weight", "must be >= 0")

    def scale(self, terrain: TerrainMap | None) -> float:
        """``weight / (h_max - h_min)`` of ``terrain``; a one-line error without a map or on a flat one."""
        if terrain is None:
            raise CostModelError(f"cost model {self.name!r}: prices depend on the map; pass terrain=")
        if not terrain.relief > 0:
            raise CostModelError(
                f"cost model {self.name!r}: map {terrain.name or terrain.source!r} is flat (every cell "
                f"{terrain.lowest:g} m high) and the model divides by its relief h_max - h_min"
            )
        return self.weight / terrain.relief

    @abc.abstractmethod
    def excess(self, dh: np.ndarray, z_to: np.ndarray, terrain: TerrainMap) -> np.ndarray:
        """The term ``x`` that ``weight / (h_max - h_min)`` multiplies, elementwise."""

    def price(self, d_xy: np.ndarray, dh: np.ndarray, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise CostModelError(f"cost model {self.name!r}: prices depend on the map; use move_terms(terrain=)")

    def move_terms(
        self,
        d_xy: np.ndarray | float,
        dh: np.ndarray | float,
        *,
        terrain: TerrainMap | None = None,
        z_to: np.ndarray | float | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        scale = self.scale(terrain)
        if z_to is None:
            raise CostModelError(f"cost model {self.name!r}: prices depend on the moves' heights; pass z_to=")
        d_xy = np.asarray(d_xy, dtype=np.float64)
        dh = np.asarray(dh, dtype=np.float64)
        distance = np.hypot(d_xy, dh)
        energy = distance * (scale * self.excess(dh, np.asarray(z_to, dtype=np.float64), terrain))
        return energy, distance, distance + energy, self.passable_slope(d_xy, dh)

    def flat_move_cost(self, cell_size: float) -> float:
        """``cell_size``: a flat move at the map's lowest height (the cheapest, under both objectives)."""
        return float(cell_size)

    def climb_bound(self, terrain: TerrainMap) -> float:
        """What the lower bound charges per metre of net climb to the goal: 0 (the subclass may do better)."""
        return 0.0

    def lower_bound(self, terrain: TerrainMap, goal: Cell) -> np.ndarray:
        """``sqrt(L^2 + dz^2) + climb_bound * max(0, dz)``: every move costs at least its 3-D length,
        and at least :meth:`climb_bound` more per metre it climbs (both subadditive: consistent)."""
        self.scale(terrain)  # a flat map is an error here too
        octile, dz = octile_and_climb(terrain, goal)
        return np.hypot(octile, dz) + self.climb_bound(terrain) * np.maximum(0.0, dz)

    def kernel(self) -> MoveKernel | None:
        """The subclass's kind with the slope limit and ``weight`` (the map's part: :meth:`map_kernel`),
        unless a plug-in deriving from it prices otherwise."""
        owner = _RELIEF_KINDS.get(type(self).excess)
        if owner is None or not self.inherits(owner):
            return None
        return MoveKernel(owner.kind, (*self.slope_coef, self.weight))

    def map_kernel(self, terrain: TerrainMap) -> MoveKernel | None:
        """The kind with the slope limit, the map's ``weight / (h_max - h_min)``, ``h_min`` and
        :meth:`climb_bound`."""
        kernel = self.kernel()
        if kernel is None:
            return None
        coef = (*self.slope_coef, self.scale(terrain), terrain.lowest, self.climb_bound(terrain))
        return MoveKernel(kernel.kind, coef)


@dataclass(frozen=True, kw_only=True)
class PassageSlopeUphillCost(PassageReliefCost):
    """``s * (1 + weight * max(0, dh) / (h_max - h_min))``: PASSAGE v1.0's slope-uphill objective."""

    name: str = "passage-v1-slope-uphill"
    kind: ClassVar[int] = KIND_PASSAGE_SLOPE
    weight: float = field(
        default=PASSAGE_V1_SLOPE_UPHILL_WEIGHT,
        metadata={"doc": "weight of the climb over the map's relief (PASSAGE v1.0: 8886.2)"},
    )

    def excess(self, dh: np.ndarray, z_to: np.ndarray, terrain: TerrainMap) -> np.ndarray:
        """The move's climb, ``max(0, dh)``."""
        return np.maximum(0.0, dh)

    def climb_bound(self, terrain: TerrainMap) -> float:
        """``scale * cell_size``: a move is at least ``cell_size`` long, so a metre of its climb costs
        at least that much more than its length."""
        return self.scale(terrain) * terrain.cell_size


@dataclass(frozen=True, kw_only=True)
class PassageElevationCost(PassageReliefCost):
    """``s * (1 + weight * (h_v - h_min) / (h_max - h_min))``: PASSAGE v1.0's elevation objective."""

    name: str = "passage-v1-elevation"
    kind: ClassVar[int] = KIND_PASSAGE_ELEVATION
    weight: float = field(
        default=PASSAGE_V1_ELEVATION_WEIGHT,
        metadata={"doc": "weight of the destination's height over the map's relief (PASSAGE v1.0: 62.4)"},
    )

    def excess(self, dh: np.ndarray, z_to: np.ndarray, terrain: TerrainMap) -> np.ndarray:
        """The height of the cell moved to above the map's lowest, ``h_v - h_min``."""
        return z_to - terrain.lowest


_RELIEF_KINDS: dict[Callable[..., np.ndarray], type[PassageReliefCost]] = {
    PassageSlopeUphillCost.excess: PassageSlopeUphillCost,
    PassageElevationCost.excess: PassageElevationCost,
}
"""Which built-in class each ``excess`` is: a plug-in that redefines it gets no kernel."""


@dataclass(frozen=True)
class _Entry:
    """A registered name: the model class and the defaults it overrides under that name."""

    cls: type[CostModel]
    fixed: dict[str, Any]
    doc: str = ""
    """What the name prices, where the class's docstring (written for its default name) would mislead."""


_REGISTRY: dict[str, _Entry] = {}


def register_cost_model(
    name: str, *, doc: str = "", **fixed: Any
) -> Callable[[type[CostModel]], type[CostModel]]:
    """Decorator: register a :class:`CostModel` dataclass as ``name``, its defaults changed by ``fixed``.

    The same class may be registered under several names with other defaults (the ``distance``
    preset is :class:`PaperCost` with ``w_energy=0``), each with its own one-line ``doc`` for
    ``--describe-cost`` (default: the class's docstring's first paragraph). Registering the same
    again is harmless.
    """

    def decorator(cls: type[CostModel]) -> type[CostModel]:
        if not (isinstance(cls, type) and issubclass(cls, CostModel) and dataclasses.is_dataclass(cls)):
            raise CostModelError(f"cost model {name!r}: {cls!r} is not a CostModel dataclass")
        entry = _Entry(cls, dict(fixed), doc)
        if _REGISTRY.get(name, entry) != entry:
            raise CostModelError(f"a cost model named {name!r} is already registered")
        declared = {param.name for param in _fields(cls)}
        unknown = [key for key in fixed if key not in declared]
        if unknown:
            raise CostModelError(f"cost model {name!r}: {cls.__name__} has no parameter {unknown[0]!r}")
        _REGISTRY[name] = entry
        return cls

    return decorator


def available_cost_models() -> list[str]:
    """Every registered name, sorted."""
    return sorted(_REGISTRY)


def _entry(name: str) -> _Entry:
    if name not in _REGISTRY:
        raise CostModelError(f"unknown cost model {name!r}; available: {', '.join(available_cost_models())}")
    return _REGISTRY[name]


def _fields(cls: type[CostModel]) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if f.name != "name"]


def cost_parameters(name: str) -> dict[str, tuple[Any, str]]:
    """``parameter -> (default under this name, doc)`` of the model registered as ``name``."""
    entry = _entry(name)
    return {
        f.name: (entry.fixed.get(f.name, f.default), f.metadata.get("doc", "")) for f in _fields(entry.cls)
    }


def get_cost_model(name: str = DEFAULT_COST_MODEL, params: Mapping[str, Any] | None = None) -> CostModel:
    """Build the model registered as ``name`` with ``params`` (strings are parsed as the default's kind).

    An unknown model or parameter, or a bad value, raises a one-line :class:`CostModelError`.
    """
    entry = _entry(name)
    defaults = cost_parameters(name)
    values = dict(entry.fixed)
    for key, value in (params or {}).items():
        if key not in defaults:
            listing = ", ".join(f"{k} (default {d!r})" for k, (d, _) in defaults.items())
            raise CostModelError(f"cost model {name!r} has no parameter {key!r}; its parameters: {listing}")
        values[key] = _coerce(name, key, value, defaults[key][0])
    return entry.cls(name=name, **values)


def _coerce(model: str, key: str, value: Any, default: Any) -> Any:
    """``value`` as the kind of ``default`` (a command-line string is parsed)."""
    kind = type(default)
    if isinstance(value, str) and kind is not str:
        try:
            value = kind(value.strip())
        except ValueError:
            raise CostModelError(
                f"cost model {model!r}: parameter {key} = {value!r} is not {kind.__name__}"
            ) from None
    if kind is float and isinstance(value, int | float) and not isinstance(value, bool):
        value = float(value)
        if not math.isfinite(value):  # inf or nan prices nothing, and is not valid JSON in meta.json
            raise CostModelError(f"cost model {model!r}: parameter {key} = {value!r} is not a finite number")
    return value


def parse_cost_params(items: Sequence[str]) -> dict[str, str]:
    """``("mu=0.3", ...)`` as ``{"mu": "0.3", ...}``: the ``--cost NAME=VALUE`` options."""
    parsed: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not (sep and key and value.strip()):
            raise CostModelError(f"--cost {item!r}: expected NAME=VALUE, e.g. mu=0.3 (see --describe-cost)")
        if key in parsed:
            raise CostModelError(f"--cost {item!r}: {key} is given twice")
        parsed[key] = value
    return parsed


def resolve_cost_model(model: CostModel | str | None) -> CostModel:
    """A model as given to the environment or a study: an instance, a registered name, or None (paper)."""
    if model is None:
        return PaperCost()
    if isinstance(model, str):
        return get_cost_model(model)
    if not isinstance(model, CostModel):
        raise CostModelError(
            f"a cost model must be a CostModel or a registered name, got {type(model).__name__}"
        )
    return model


def model_label(model: CostModel) -> str:
    """``name`` and every parameter that differs from the name's defaults: ``paper mu=0.3``."""
    defaults = cost_parameters(model.name) if model.name in _REGISTRY else {}
    changed = [
        f"{f.name}={_shown(getattr(model, f.name))}"
        for f in _fields(type(model))
        if f.name not in defaults or defaults[f.name][0] != getattr(model, f.name)
    ]
    return " ".join([model.name, *changed])


def _shown(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


KERNEL_NOTE = {
    True: "compiled kernel: yes (moves priced when a search relaxes them)",
    False: "compiled kernel: no (every move of a map priced before a search)",
}
"""What ``--describe-cost`` says of a model with and without a :meth:`CostModel.kernel`."""


def describe_cost_models() -> str:
    """What ``bench.run --describe-cost`` prints: every model's summary, whether it has a compiled
    kernel (:meth:`CostModel.kernel`), and its parameters."""
    lines = []
    for name in available_cost_models():
        entry = _entry(name)
        doc = entry.doc or inspect.getdoc(entry.cls) or ""
        summary = " ".join(doc.split("\n\n")[0].split()) or "(no description)"
        if entry.fixed:
            summary += (
                f" {entry.cls.__name__} with " + ", ".join(f"{k}={v!r}" for k, v in entry.fixed.items()) + "."
            )
        lines.append(f"{name}: {summary}")
        lines.append(f"  {KERNEL_NOTE[get_cost_model(name).kernel() is not None]}")
        params = cost_parameters(name)
        width = max((len(key) for key in params), default=0)
        for key, (default, text) in params.items():
            lines.append(f"  {key:<{width}}  default {default!r:<8}  {text}")
    return "\n".join(lines)


register_cost_model(DEFAULT_COST_MODEL)(PaperCost)
register_cost_model(
    "distance", doc="3-D distance only: the paper's model without its energy term, the same slope limit.",
    w_energy=0.0,
)(PaperCost)  # fmt: skip
register_cost_model(
    "energy", doc="Slope energy only: the paper's model without its distance term, the same slope limit.",
    w_distance=0.0,
)(PaperCost)  # fmt: skip
register_cost_model("passage-energy")(PassageEnergyCost)
register_cost_model("passage-v1-energy", weight=PASSAGE_V1_ENERGY_WEIGHT)(PassageEnergyCost)
register_cost_model("passage-v1-slope-uphill")(PassageSlopeUphillCost)
register_cost_model("passage-v1-elevation")(PassageElevationCost)
