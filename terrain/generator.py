"""Seeded generator of paper-style 2.5D maps (contract section 1).

A map is a sum of smooth hills and valleys plus optional multi-octave value-noise
detail, normalised to a height range (default 0..200 m on 100 x 100 cells of 100 m,
the paper's "10 km x 10 km area with an altitude of 200 m").

Every length of the terrain (hill widths, noise wavelengths) is a fraction of the
map's shorter side, so a 1000 x 1000 map is the same kind of landscape sampled more
finely, not 100 times as many small bumps.

Determinism: the same seed and :class:`GeneratorParams` give byte-identical elevations
on any machine. The generator therefore draws only from ``numpy.random.default_rng(seed)``
with ``random``/``uniform`` (pure integer and arithmetic code), and computes the terrain
with ``+ - * /`` only. Those are correctly rounded in IEEE 754; numpy's ``exp``/``sin``
may take CPU-specific SIMD paths that differ in the last bit. That is why a hill is the
polynomial bump ``(1 - r^2 / (16 sigma^2))^8`` (which converges to the Gaussian
``exp(-r^2 / (2 sigma^2))`` and differs from it by < 0.02) instead of ``exp``, and why no
reduction or BLAS call, whose summation order may vary, touches the elevations.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from terrain.errors import MapError
from terrain.maps import TerrainMap


@dataclass(frozen=True)
class GeneratorParams:
    """What shapes a generated map; JSON-serialisable via :func:`dataclasses.asdict`.

    The defaults are tuned for the shared cost model: energy spent climbing is recovered on
    descents gentler than the braking angle ``atan(mu)`` (5.7 degrees, 10 m per 100 m cell),
    so smooth 200 m relief alone would make the straight line energy-optimal. Rough fractal
    detail makes about a quarter of the moves steeper than that, while almost none exceed
    the 30-degree limit, so the optimal path has to pick its way round the relief.

    Arguments:
        rows, cols: grid size in cells.
        cell_size: horizontal size of a cell, metres.
        min_height, max_height: the elevations are scaled to exactly this range, metres.
        n_hills: number of hills plus valleys.
        valley_fraction: probability that a feature is a valley (negative) rather than a hill.
        width_min, width_max: a feature's width ``sigma`` is drawn uniformly from this range,
            as a fraction of the map's shorter side.
        amplitude_min: a feature's height is drawn from ``[amplitude_min, 1]`` (relative units).
        detail_amplitude: amplitude of the value-noise detail relative to a full hill; 0 = none.
        detail_octaves: number of noise octaves; each halves the wavelength.
        detail_base_cells: lattice cells across the shorter side at the coarsest octave.
        detail_persistence: amplitude ratio of one octave to the previous (higher = rougher).
    """

    rows: int = 100
    cols: int = 100
    cell_size: float = 100.0
    min_height: float = 0.0
    max_height: float = 200.0
    n_hills: int = 16
    valley_fraction: float = 0.35
    width_min: float = 0.04
    width_max: float = 0.1
    amplitude_min: float = 0.4
    detail_amplitude: float = 1.5
    detail_octaves: int = 4
    detail_base_cells: int = 6
    detail_persistence: float = 0.75

    def check(self) -> None:
        """Raise :class:`MapError` naming the parameter if the parameters cannot make a map."""
        problems = []
        if self.rows < 2 or self.cols < 2:
            problems.append(f"rows and cols must be >= 2, got {self.rows} x {self.cols}")
        if not self.cell_size > 0:
            problems.append(f"cell_size must be > 0, got {self.cell_size}")
        if not self.max_height >= self.min_height:
            problems.append(f"max_height {self.max_height} < min_height {self.min_height}")
        if self.n_hills < 0 or self.detail_octaves < 0 or self.detail_base_cells < 1:
            problems.append("n_hills and detail_octaves must be >= 0 and detail_base_cells >= 1")
        if not 0 <= self.valley_fraction <= 1:
            problems.append(f"valley_fraction must be in [0, 1], got {self.valley_fraction}")
        if not 0 < self.width_min <= self.width_max:
            problems.append(f"need 0 < width_min <= width_max, got {self.width_min}, {self.width_max}")
        if not 0 <= self.amplitude_min <= 1 or self.detail_amplitude < 0 or self.detail_persistence < 0:
            problems.append("amplitude_min must be in [0, 1], detail_amplitude and detail_persistence >= 0")
        if problems:
            raise MapError("generator parameters: " + "; ".join(problems))


def generate_map(seed: int, params: GeneratorParams | None = None, name: str = "") -> TerrainMap:
    """A seeded paper-style map; metadata ``{"seed": seed, "generator": asdict(params)}``."""
    params = params or GeneratorParams()
    params.check()
    rng = np.random.default_rng(seed)
    z = _hills(rng, params)
    if params.detail_amplitude > 0 and params.detail_octaves > 0:
        z += _value_noise(rng, params)
    z = _normalise(z, params.min_height, params.max_height)
    metadata = {"seed": int(seed), "generator": asdict(params)}
    return TerrainMap(z, params.cell_size, name=name, metadata=metadata)


def _hills(rng: np.random.Generator, params: GeneratorParams) -> np.ndarray:
    """Sum of ``n_hills`` Gaussian-like bumps with random centre, width, height and sign."""
    rows, cols = params.rows, params.cols
    side = float(min(rows, cols))
    r = np.arange(rows, dtype=np.float64)[:, None]
    c = np.arange(cols, dtype=np.float64)[None, :]
    z = np.zeros((rows, cols))
    for _ in range(params.n_hills):
        centre_r = rng.uniform(0.0, rows - 1.0)
        centre_c = rng.uniform(0.0, cols - 1.0)
        sigma = side * rng.uniform(params.width_min, params.width_max)
        height = rng.uniform(params.amplitude_min, 1.0)
        if rng.random() < params.valley_fraction:
            height = -height
        squared = ((r - centre_r) * (r - centre_r) + (c - centre_c) * (c - centre_c)) / (16.0 * sigma * sigma)
        base = np.maximum(0.0, 1.0 - squared)
        base = base * base  # ^2
        base = base * base  # ^4
        z += height * (base * base)  # ^8
    return z


def _value_noise(rng: np.random.Generator, params: GeneratorParams) -> np.ndarray:
    """Multi-octave value noise: random lattice values, smoothstep-interpolated, summed."""
    rows, cols = params.rows, params.cols
    side = float(min(rows, cols))
    noise = np.zeros((rows, cols))
    amplitude = params.detail_amplitude
    cells = float(params.detail_base_cells)
    for _ in range(params.detail_octaves):
        spacing = side / cells  # map cells per lattice cell
        lattice_r = int(np.ceil((rows - 1) / spacing)) + 2
        lattice_c = int(np.ceil((cols - 1) / spacing)) + 2
        lattice = rng.uniform(-1.0, 1.0, size=(lattice_r, lattice_c))
        i0, tr = _lattice_coords(rows, spacing)
        j0, tc = _lattice_coords(cols, spacing)
        tr = tr[:, None]
        top = lattice[i0][:, j0] * (1.0 - tc) + lattice[i0][:, j0 + 1] * tc
        bottom = lattice[i0 + 1][:, j0] * (1.0 - tc) + lattice[i0 + 1][:, j0 + 1] * tc
        noise += amplitude * (top * (1.0 - tr) + bottom * tr)
        amplitude *= params.detail_persistence
        cells *= 2.0
    return noise


def _lattice_coords(n: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Lattice index below each of ``n`` cells and its smoothstep weight towards the next one."""
    u = np.arange(n, dtype=np.float64) / spacing
    index = np.floor(u).astype(np.int64)
    t = u - index
    t = t * t * (3.0 - 2.0 * t)
    return index, t


def _normalise(z: np.ndarray, low: float, high: float) -> np.ndarray:
    """Scale ``z`` linearly onto ``[low, high]`` (a flat ``z`` becomes ``low`` everywhere)."""
    z_min, z_max = z.min(), z.max()
    if z_max == z_min:
        return np.full_like(z, low)
    return low + ((z - z_min) / (z_max - z_min)) * (high - low)
