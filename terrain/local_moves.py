"""The passable moves out of a cell, priced when first asked: for planners that read only a few cells.

:meth:`terrain.cost.CostModel.edge_costs` prices every move of a map at once (seconds on a
2000 x 2000 map). A planner that walks (LOPA's rollout) or a check that looks at two cells
(:func:`terrain.query.isolation_error`) needs the moves out of the cells it visits only;
:class:`LocalMoves` prices those with the same :meth:`~terrain.cost.CostModel.move_terms`, the same
height differences and the same off-map and no-go rules, so its answers are ``edge_costs``'s.
"""

from __future__ import annotations

import numpy as np

from terrain.cost import CostModel
from terrain.maps import TerrainMap
from terrain.moves import MOVE_ARRAY, MOVE_LENGTH_CELLS


class LocalMoves:
    """``passable[:, r, c]`` of ``model.edge_costs(terrain)``, computed per cell and kept.

    Indexing takes exactly ``[:, row, col]`` (how the rollout and the query checks read the
    full array) and returns the (8,) bool array of the moves out of ``(row, col)``.
    """

    def __init__(self, terrain: TerrainMap, model: CostModel) -> None:
        self.terrain = terrain
        self.model = model
        self._d_xy = terrain.cell_size * MOVE_LENGTH_CELLS
        self._known: dict[tuple[int, int], np.ndarray] = {}

    def __getitem__(self, index: tuple[slice, int, int]) -> np.ndarray:
        moves, r, c = index
        if moves != slice(None):
            raise TypeError(f"LocalMoves takes [:, row, col], got {index!r}")
        cell = (int(r), int(c))
        if cell not in self._known:
            self._known[cell] = self._price(*cell)
        return self._known[cell]

    def _price(self, r: int, c: int) -> np.ndarray:
        """The 8 moves out of ``(r, c)``: passable when inside the map, not into no-go, not too steep."""
        z = self.terrain.elevation
        rows, cols = z.shape
        nr, nc = r + MOVE_ARRAY[:, 0], c + MOVE_ARRAY[:, 1]
        inside = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
        tr, tc = np.where(inside, nr, r), np.where(inside, nc, c)
        dh = np.where(inside, z[tr, tc] - z[r, c], 0.0)
        if self.terrain.nogo is not None:
            inside &= ~self.terrain.nogo[tr, tc]
        passable = self.model.move_terms(self._d_xy, dh, terrain=self.terrain, z_to=z[tr, tc])[3]
        return passable & inside
