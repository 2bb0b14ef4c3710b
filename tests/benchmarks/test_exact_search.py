"""Exact search side by side: ``astar``, networkx's ``astar_path`` and scipy's Dijkstra, on the same graphs.

A benchmark, deselected by default (pyproject's addopts); run it with ``make benchmark`` or::

    .venv/bin/pytest tests/benchmarks/test_exact_search.py -m benchmark --benchmark-enable \\
        --benchmark-json runs/exact_search.json

The graphs: one query of the paper ``test`` set (100 x 100) and the first query of the
``large-test`` maps of 500, 1000 and 2000 cells a side. Every solver gets the same priced moves:
``astar`` runs on the map's :class:`~terrain.cost.EdgeCosts` (its per-map set-up,
``Planner.run(..., setup=...)``), scipy and networkx on :func:`terrain.graph.grid_graph` built
from the same edges, networkx's A* with the same heuristic (:func:`terrain.cost.cost_lower_bound`).
Building the graphs and pricing the moves is outside the timed call, except in
``test_astar[with-pricing-...]``, which times set-up and query together (under the paper model,
whose kernel prices moves lazily, the set-up is nothing: ``tests/benchmarks/test_lazy_vs_eager.py``
sets lazy against whole-map pricing). ``test_search_core`` times
:func:`planners.search.best_first_search` alone on the priced table (heuristic computed beforehand). Each
solver's Cost must equal scipy's optimum, so a fast wrong answer cannot post a time;
``extra_info`` records the Cost and the expansions. The ratio of the times is read off the
group's table (or the JSON).

Memory: the graphs are a module-scoped fixture per case, so pytest runs the tests case by case
and holds one case's graphs at a time (all of ``make benchmark`` peaked at 3798 MiB resident).
networkx keeps a graph as dicts of dicts (a few hundred bytes per edge): it runs on 100 x 100 and
500 x 500 (2 million edges) and is skipped on the larger maps (with its 1000 x 1000 graph the run
peaked at 3975 MiB).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph

import planners  # noqa: F401 (importing registers the built-in planners)
from planners.base import PlanOptions
from planners.registry import get_planner
from planners.search import Heuristic, best_first_search
from terrain.cost import EdgeCosts, PaperCost, cost_lower_bound, path_metrics, validate_path
from terrain.graph import grid_graph
from terrain.kernels import map_pricing
from terrain.maps import TerrainMap
from terrain.moves import Cell
from terrain.plumbing.errors import LopaBenchError

CASES = {"100x100": ("test", "test_000", "case1"), "500x500": ("large-test", "large_500", "q0")}
CASES["1000x1000"] = ("large-test", "large_1000", "q0")
CASES["2000x2000"] = ("large-test", "large_2000", "q0")
NETWORKX_MAX_CELLS = 250_000
"""Largest map networkx is run on: its graph of a 1000 x 1000 map takes about 3.5 GB (measured), which
with the rest of the run passes ``make benchmark``'s 4 GB."""
NETWORKX_CHUNK = 500_000
"""Edges handed to networkx at a time."""


@dataclass
class Graph:
    """One query and its map priced once, shared by every solver of a case (``case``: its name)."""

    case: str
    terrain: TerrainMap
    start: Cell
    goal: Cell
    edges: EdgeCosts
    csr: scipy.sparse.csr_matrix
    optimum: float


@pytest.fixture(scope="module", params=list(CASES))
def graph(request) -> Graph:
    """The case's map, query, priced moves, CSR graph and exact optimum (one case at a time)."""
    from terrain.mapsets import load_map_set

    set_name, map_name, query_name = CASES[request.param]
    try:
        map_set = load_map_set(set_name)
    except LopaBenchError as exc:
        pytest.skip(f"map set {set_name!r} unavailable: {exc}")
    (query,) = [q for q in map_set.queries if q.map == map_name and q.query == query_name]
    terrain = map_set.load(map_name)
    edges = PaperCost().edge_costs(terrain)
    csr = grid_graph(terrain, edges=edges)
    cols = terrain.shape[1]
    dist = scipy.sparse.csgraph.dijkstra(csr, indices=query.start[0] * cols + query.start[1])
    optimum = float(dist[query.goal[0] * cols + query.goal[1]])
    return Graph(request.param, terrain, query.start, query.goal, edges, csr, optimum)


def rounds(case: str) -> int:
    return 5 if case == "100x100" else 1


def record(benchmark, graph: Graph, solver: str, cost: float, expanded: int | None) -> None:
    """Check the solver's Cost against the optimum and note what it did."""
    benchmark.extra_info.update({"solver": solver, "cost": cost, "optimum": graph.optimum})
    benchmark.extra_info["expanded"] = expanded
    assert cost == pytest.approx(graph.optimum, rel=1e-9)


@pytest.mark.benchmark
@pytest.mark.parametrize("pricing", [False, True], ids=["priced", "with-pricing"])
def test_astar(benchmark, graph, pricing):
    """astar's query on the priced moves; with ``pricing``, its set-up (pricing) and query together."""
    planner, options = get_planner("astar"), PlanOptions(time_limit=600.0)
    setup = planner.setup(graph.terrain, options.cost_model, graph.edges)
    planner.run(graph.terrain, graph.start, graph.goal, options, setup)  # warm-up: numba's first call
    benchmark.group = graph.case
    result = benchmark.pedantic(
        planner.run,
        args=(graph.terrain, graph.start, graph.goal, options),
        kwargs={} if pricing else {"setup": setup},
        rounds=rounds(graph.case),
        iterations=1,
    )
    validate_path(graph.terrain, result.path, graph.start, graph.goal)
    solver = "astar (with pricing)" if pricing else "astar"
    record(benchmark, graph, solver, path_metrics(graph.terrain, result.path).cost, result.expanded)


@pytest.mark.benchmark
def test_search_core(benchmark, graph):
    """The compiled search core alone, on the priced moves with A*'s heuristic computed beforehand."""
    pricing = map_pricing(graph.terrain, PaperCost(), graph.edges)
    args = (
        pricing,
        Heuristic.from_table(cost_lower_bound(graph.terrain, graph.goal)),
        graph.start,
        graph.goal,
        600.0,
    )
    best_first_search(*args)  # warm-up
    benchmark.group = graph.case
    outcome = benchmark.pedantic(best_first_search, args=args, rounds=rounds(graph.case), iterations=1)
    validate_path(graph.terrain, outcome.path, graph.start, graph.goal)
    record(benchmark, graph, "search core", path_metrics(graph.terrain, outcome.path).cost, outcome.expanded)


def scipy_path(graph: Graph) -> tuple[list[Cell], int]:
    """scipy's Dijkstra from the start (no early exit: it settles every reachable cell)."""
    cols = graph.terrain.shape[1]
    source, target = graph.start[0] * cols + graph.start[1], graph.goal[0] * cols + graph.goal[1]
    dist, pred = scipy.sparse.csgraph.dijkstra(graph.csr, indices=source, return_predecessors=True)
    nodes = [target]
    while nodes[-1] != source:
        nodes.append(int(pred[nodes[-1]]))
    return [(n // cols, n % cols) for n in reversed(nodes)], int(np.isfinite(dist).sum())


@pytest.mark.benchmark
def test_scipy_dijkstra(benchmark, graph):
    benchmark.group = graph.case
    path, settled = benchmark.pedantic(scipy_path, args=(graph,), rounds=rounds(graph.case), iterations=1)
    validate_path(graph.terrain, path, graph.start, graph.goal)
    record(benchmark, graph, "scipy dijkstra", path_metrics(graph.terrain, path).cost, settled)


@pytest.mark.benchmark
def test_networkx_astar(benchmark, graph):
    nx = pytest.importorskip("networkx")
    if graph.terrain.rows * graph.terrain.cols > NETWORKX_MAX_CELLS:
        pytest.skip(f"networkx is not run on {graph.case}: its graph would take over 3.5 GB")
    coo = graph.csr.tocoo()
    digraph = nx.DiGraph()
    for chunk in range(0, coo.nnz, NETWORKX_CHUNK):  # in chunks: no 8-million-entry Python lists
        part = slice(chunk, chunk + NETWORKX_CHUNK)
        edges = zip(coo.row[part].tolist(), coo.col[part].tolist(), coo.data[part].tolist(), strict=True)
        digraph.add_weighted_edges_from(edges)
    del coo
    cols = graph.terrain.shape[1]
    lower = cost_lower_bound(graph.terrain, graph.goal).ravel().tolist()
    source, target = graph.start[0] * cols + graph.start[1], graph.goal[0] * cols + graph.goal[1]
    benchmark.group = graph.case
    nodes = benchmark.pedantic(
        nx.astar_path,
        args=(digraph, source, target),
        kwargs={"heuristic": lambda u, _v: lower[u], "weight": "weight"},
        rounds=rounds(graph.case),
        iterations=1,
    )
    path = [(n // cols, n % cols) for n in nodes]
    validate_path(graph.terrain, path, graph.start, graph.goal)
    record(benchmark, graph, "networkx astar_path", path_metrics(graph.terrain, path).cost, None)
