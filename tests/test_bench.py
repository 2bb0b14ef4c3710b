"""The bench harness on a tiny 2-map set: the contract's files, failure rows, resume, workers, CLI errors."""

from __future__ import annotations

import csv
import json
import multiprocessing
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import one_error_line, random_map, read_csv

from bench.harness.records import RUN_COLUMNS, RunRow, RunStore
from bench.harness.runner import row_seed
from bench.report.summary import bootstrap_mean_ci
from bench.report.tables import CaseRow, case_table, render_markdown, render_tex
from bench.run import BenchConfig, main, run_benchmark
from planners.base import Planner, PlanResult
from planners.registry import get_planner, register_planner
from terrain.cost import validate_path
from terrain.maps import TerrainMap
from terrain.mapsets import Query, write_map_set

CLASSICAL = ("planners.dijkstra", "planners.astar")  # registered explicitly, for loky workers too
CONTRACT_HEADER = (
    "map,query,planner,repeat,success,energy_kj,distance_m,sum,cost,optimum,ratio,"
    "time_s,setup_s,network_s,expanded,steps,peak_rss_mb,error"
)
COUNTS: dict[str, Path] = {}
"""Call-count files per test planner: planners run in forked workers, so counts go through files."""


@register_planner("test_raises")
class RaisingPlanner(Planner):
    def solve(self, problem):
        raise RuntimeError("deliberately broken\nsecond line")


@register_planner("test_jumps")
class JumpingPlanner(Planner):
    """Returns start -> goal in one 'move': invalid unless they are neighbours."""

    def solve(self, problem):
        return PlanResult(path=[problem.start, problem.goal], expanded=2)


@register_planner("test_none")
class NonePlanner(Planner):
    def solve(self, problem):
        return None


def count_call(name: str) -> int:
    """Record one call of planner ``name`` (in whatever process it runs); the calls so far."""
    with open(COUNTS[name], "a") as handle:
        handle.write("x")
    return COUNTS[name].stat().st_size


def calls(name: str) -> int:
    return COUNTS[name].stat().st_size if COUNTS[name].exists() else 0


@register_planner("test_counting")
class CountingPlanner(Planner):
    """Dijkstra's path, counting how often it is asked."""

    def solve(self, problem):
        count_call("counting")
        return get_planner("dijkstra").solve(problem)


@register_planner("test_interrupting")
class InterruptingPlanner(Planner):
    """Presses Ctrl-C (SIGINT to the harness) on its fourth call (the first is the worker's
    warm-up query), then waits to be stopped."""

    def solve(self, problem):
        if count_call("interrupting") == 4:
            os.kill(os.getppid(), signal.SIGINT)
            time.sleep(60)
        return get_planner("dijkstra").solve(problem)


@pytest.fixture(autouse=True)
def call_counts(tmp_path_factory):
    for name in ("counting", "interrupting"):
        COUNTS[name] = tmp_path_factory.mktemp("calls") / name


@pytest.fixture(scope="module")
def map_set(tmp_path_factory) -> Path:
    """Two 20x20 maps: a gentle random one, and a flat one whose 'blocked' goal sits in a steep pit."""
    gentle = random_map(7, 20.0, 20, "a")
    pit = np.zeros((20, 20))
    pit[9:12, 9:12] = 500.0
    pit[10, 10] = 0.0  # every move into or out of (10, 10) is far steeper than 30 degrees
    walled = TerrainMap(pit, 100.0, name="b")
    queries = [
        Query("a", "case1", (1, 1), (18, 17)),
        Query("a", "q2", (18, 2), (3, 15)),
        Query("b", "case2", (0, 0), (19, 19)),
        Query("b", "blocked", (0, 19), (10, 10)),
    ]
    return write_map_set(tmp_path_factory.mktemp("set") / "tiny", [gentle, walled], queries)


def config(map_set: Path, out: Path, planners: tuple[str, ...], **kw) -> BenchConfig:
    return BenchConfig(
        maps=str(map_set),
        planners=planners,
        out=out,
        plugins=CLASSICAL,
        progress=False,
        **{"figures": False, **kw},
    )


def read_runs(out: Path) -> list[dict[str, str]]:
    return read_csv(out / "runs.csv")


def read_paths(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "paths.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def full_run(map_set, tmp_path_factory) -> Path:
    planners = ("dijkstra", "astar", "test_raises", "test_jumps", "test_none")
    return run_benchmark(config(map_set, tmp_path_factory.mktemp("out"), planners, figures=True))


def test_runs_csv_has_the_contracts_columns_and_one_row_per_key(full_run):
    header = (full_run / "runs.csv").read_text().splitlines()[0]
    assert header == CONTRACT_HEADER == ",".join(RUN_COLUMNS)
    rows = read_runs(full_run)
    assert len(rows) == 4 * 5
    assert len({(r["map"], r["query"], r["planner"], r["repeat"]) for r in rows}) == len(rows)
    assert {r["success"] for r in rows} == {"True", "False"}


def test_astar_and_dijkstra_reach_the_optimum(full_run):
    rows = [
        r for r in read_runs(full_run) if r["planner"] in ("astar", "dijkstra") and r["query"] != "blocked"
    ]
    assert len(rows) == 6
    for row in rows:
        assert row["success"] == "True"
        assert float(row["ratio"]) == pytest.approx(1.0, abs=1e-9)
        assert float(row["cost"]) == pytest.approx(float(row["optimum"]), rel=1e-12)
        assert float(row["sum"]) == pytest.approx(float(row["energy_kj"]) + float(row["distance_m"]))
        assert int(row["steps"]) > 0


def test_failures_are_rows_with_a_one_line_reason(full_run):
    rows = {(r["query"], r["planner"]): r for r in read_runs(full_run)}
    raised, jumped, none = (
        rows["case1", "test_raises"],
        rows["case1", "test_jumps"],
        rows["case1", "test_none"],
    )
    assert "RuntimeError: deliberately broken second line" in raised["error"]
    assert "invalid path" in jumped["error"] and "not one of the 8 moves" in jumped["error"]
    assert "NoneType" in none["error"]
    for row in (raised, jumped, none):
        assert row["success"] == "False"
        assert all(row[c] == "" for c in ("energy_kj", "distance_m", "sum", "cost", "ratio", "steps"))
        assert float(row["optimum"]) > 0
        assert "\n" not in row["error"]


def test_unreachable_goal_has_no_optimum_and_no_success(full_run):
    blocked = [r for r in read_runs(full_run) if r["query"] == "blocked"]
    assert len(blocked) == 5
    for row in blocked:
        assert row["optimum"] == "" and row["success"] == "False" and row["error"]


def test_paths_jsonl_matches_runs_and_paths_are_valid(full_run, map_set):
    from terrain.mapsets import load_map_set

    paths = read_paths(full_run)
    rows = read_runs(full_run)
    assert [(p["map"], p["query"], p["planner"], str(p["repeat"])) for p in paths] == [
        (r["map"], r["query"], r["planner"], r["repeat"]) for r in rows
    ]
    queries = {(q.map, q.query): q for q in load_map_set(map_set).queries}
    for record, row in zip(paths, rows, strict=True):
        if row["success"] == "True":
            q = queries[record["map"], record["query"]]
            validate_path(
                load_map_set(map_set).load(q.map), [tuple(c) for c in record["path"]], q.start, q.goal
            )
            assert len(record["path"]) == int(row["steps"]) + 1
        else:
            assert record["path"] is None


def test_tables_summary_comparison_figures_and_meta_are_written(full_run, map_set):
    tables = full_run / "tables"
    for stem in ("case1", "case2", "summary"):
        for ext in ("csv", "tex", "md"):
            assert (tables / f"{stem}.{ext}").stat().st_size > 0
    assert "\\toprule" in (tables / "case1.tex").read_text()
    md = (tables / "case1.md").read_text()
    assert "| A* |" in md and "| Dijkstra |" in md and "failed" in md
    assert not (tables / "paper_vs_ours.md").exists()  # only the shipped test set holds the paper's cases
    summary = list(csv.DictReader((tables / "summary.csv").read_text().splitlines()))
    by_planner = {s["planner"]: s for s in summary}
    assert float(by_planner["astar"]["mean_ratio"]) == pytest.approx(1.0, abs=1e-9)
    assert float(by_planner["astar"]["p90_ratio"]) == pytest.approx(1.0, abs=1e-9)
    assert float(by_planner["astar"]["share_optimal"]) == 1.0
    # success counts the 3 queries with a reachable goal, not 'blocked'
    assert (by_planner["astar"]["n_reachable"], by_planner["astar"]["n_success"]) == ("3", "3")
    assert float(by_planner["astar"]["success_rate"]) == 1.0
    assert float(by_planner["test_raises"]["success_rate"]) == 0.0
    assert by_planner["test_raises"]["p90_ratio"] == "" and by_planner["test_raises"]["share_optimal"] == ""
    assert "reachable goal" in (tables / "summary.md").read_text()
    figures = sorted(p.name for p in (full_run / "figures").glob("*.png"))
    assert {p.with_suffix(".pdf").name for p in (full_run / "figures").glob("*.png")} == {
        p.name for p in (full_run / "figures").glob("*.pdf")
    }  # every figure also as a vector PDF
    assert {"paths_case1.png", "profile_case2.png", "search_case1.png", "ratio_to_optimum.png"} <= set(
        figures
    )
    assert all((full_run / "figures" / name).stat().st_size < 1_000_000 for name in figures)
    meta = json.loads((full_run / "meta.json").read_text())
    assert meta["complete"] is True and meta["seed"] == 0
    assert set(meta["map_files"]) == {"a.npz", "b.npz"}
    assert {"numpy", "scipy", "torch", "gymnasium", "ompl", "pandas", "matplotlib", "python"} <= set(
        meta["packages"]
    )
    assert meta["cpu"]
    assert not Path(meta["python_executable"]).is_absolute()  # names no machine's directories


def test_no_temporary_files_are_left(full_run):
    assert [p for p in full_run.rglob("*") if p.name.endswith(".tmp")] == []


def test_resume_does_not_recompute(map_set, tmp_path):
    run_benchmark(config(map_set, tmp_path, ("test_counting",)))
    # 3 rows (Planner.run answers the 'blocked' query, an isolated goal, itself) and the warm-up
    assert calls("counting") == 3 + 1
    first = read_runs(tmp_path)
    run_benchmark(config(map_set, tmp_path, ("test_counting",)))
    assert calls("counting") == 4
    assert read_runs(tmp_path) == first
    run_benchmark(config(map_set, tmp_path, ("test_counting",), repeat=2))  # only repeat 1 is new
    assert calls("counting") == 4 + 3 + 1
    assert sorted({r["repeat"] for r in read_runs(tmp_path)}) == ["0", "1"]


@pytest.fixture
def sigint_raises():
    """Ctrl-C raises KeyboardInterrupt in this process, as in a terminal. A shell starts a
    background job with SIGINT ignored, and Python then leaves it ignored."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.usefixtures("sigint_raises")
def test_interrupted_run_keeps_its_rows_stops_its_workers_and_resumes(map_set, tmp_path, capsys):
    argv = ["--maps", str(map_set), "--planners", "test_interrupting", "--out", str(tmp_path), "--no-figures"]
    assert main([*argv, "--no-progress"]) == 130
    err = capsys.readouterr().err
    assert err == "interrupted after 3 of 4 runs; rerun the same command to resume\n"
    assert multiprocessing.active_children() == []  # the worker sleeping in the planner is gone
    assert len(read_runs(tmp_path)) == 3  # rows done before "Ctrl-C" ('blocked' needs no call) are on disk
    assert json.loads((tmp_path / "meta.json").read_text())["complete"] is False  # not a finished run
    with open(tmp_path / "runs.csv", "a") as handle:
        handle.write("a,q2,test_interr")  # and a torn last line, as a crash mid-write would leave
    assert main([*argv, "--no-progress"]) == 0
    assert calls("interrupting") == 4 + 2  # a new worker's warm-up, and only the interrupted row again
    rows = read_runs(tmp_path)
    assert len(rows) == 4 and all(r["planner"] == "test_interrupting" for r in rows)
    assert json.loads((tmp_path / "meta.json").read_text())["complete"] is True


def test_opening_a_folder_leaves_its_files_as_they_are_unless_a_line_is_torn(map_set, tmp_path):
    """Reading a finished run (a report, the seeds study) must not rewrite it: its rows stay in the
    run's order, not re-sorted by key; only a torn last line is mended, in that order too."""
    run_benchmark(config(map_set, tmp_path, ("dijkstra", "astar"), queries="case1,case2"))
    files = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.suffix in (".csv", ".jsonl")}
    assert [r["planner"] for r in read_runs(tmp_path)][:2] == ["dijkstra", "astar"]  # not the key order
    RunStore(tmp_path)
    assert {name: (tmp_path / name).read_bytes() for name in files} == files
    with open(tmp_path / "runs.csv", "a") as handle:
        handle.write("test_000,case1,dijk")
    RunStore(tmp_path)
    assert {name: (tmp_path / name).read_bytes() for name in files} == files


def test_resume_with_another_seed_is_refused(map_set, tmp_path, capsys):
    run_benchmark(config(map_set, tmp_path, ("astar",), queries="case1"))
    argv = [
        "--maps",
        str(map_set),
        "--planners",
        "astar",
        "--out",
        str(tmp_path),
        "--seed",
        "5",
        "--no-figures",
    ]
    assert main([*argv, "--plugin", "planners.astar", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--seed is 5 now, 0 then" in err and "start afresh" in err and err.count("\n") == 1


def test_workers_give_the_same_paths_as_serial(map_set, tmp_path):
    planners = ("dijkstra", "astar", "rrt")  # rrt: each row's seed is the row's, whichever worker runs it
    serial = run_benchmark(config(map_set, tmp_path / "serial", planners))
    parallel = run_benchmark(config(map_set, tmp_path / "parallel", planners, workers=2))
    assert read_paths(serial) == read_paths(parallel)

    def without_time(rows):
        return [{k: v for k, v in r.items() if k not in ("time_s", "setup_s", "peak_rss_mb")} for r in rows]

    assert without_time(read_runs(serial)) == without_time(read_runs(parallel))


def test_seeds_come_from_the_row_key():
    # the same in every process and on every machine (a pinned sha256, not Python's salted hash)
    assert row_seed(0, "a", "case1", "rrt") == 1898382968
    assert (
        len(
            {
                row_seed(0, "a", "case1", "rrt"),
                row_seed(1, "a", "case1", "rrt"),
                row_seed(0, "a", "q2", "rrt"),
            }
        )
        == 3
    )
    assert 0 <= row_seed(123, "m", "q", "p") < 2**31


def test_unknown_planner_fails_at_once_listing_the_planners(map_set, tmp_path, capsys):
    out = tmp_path / "never"
    rc = main(
        [
            "--maps",
            str(map_set),
            "--planners",
            "astar,nope",
            "--out",
            str(out),
            *("--plugin", "planners.astar"),
        ]
    )
    assert rc == 2
    err = one_error_line(capsys)
    assert "nope" in err and "astar" in err and "lopa" in err
    assert not out.exists()


def test_missing_map_set_fails_at_once_listing_the_shipped_sets(tmp_path, capsys):
    out = tmp_path / "never"
    rc = main(["--maps", str(tmp_path / "no_such_set"), "--planners", "dijkstra", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert "no_such_set" in err and "shipped" in err
    assert not out.exists()


def test_unknown_query_and_bad_plugin_exit_2(map_set, tmp_path, capsys):
    base = ["--maps", str(map_set), "--planners", "dijkstra", "--out", str(tmp_path / "x")]
    assert main([*base, "--queries", "case9"]) == 2
    assert "case9" in capsys.readouterr().err
    assert main([*base, "--plugin", "no_such_module_xyz"]) == 2
    assert "no_such_module_xyz" in capsys.readouterr().err


def test_plugin_module_registers_a_planner(map_set, tmp_path, monkeypatch):
    (tmp_path / "my_plugin_mod.py").write_text(
        "from planners.base import Planner\n"
        "from planners.registry import get_planner, register_planner\n"
        "@register_planner('plugin_dijkstra')\n"
        "class P(Planner):\n"
        "    def solve(self, problem):\n"
        "        return get_planner('dijkstra').solve(problem)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    argv = ["--maps", str(map_set), "--planners", "plugin_dijkstra", "--out", str(out), "--no-figures"]
    assert main([*argv, "--plugin", "planners.dijkstra", "--plugin", "my_plugin_mod", "--no-progress"]) == 0
    assert {r["success"] for r in read_runs(out) if r["query"] != "blocked"} == {"True"}


def test_non_integer_path_is_invalid(map_set, tmp_path):
    @register_planner("test_floats")
    class FloatPlanner(Planner):
        def solve(self, problem):
            path = get_planner("dijkstra").solve(problem).path
            return PlanResult(path=[(r + 0.4, c) for r, c in path])

    run_benchmark(config(map_set, tmp_path, ("test_floats",), queries="case1"))
    (row,) = read_runs(tmp_path)
    assert row["success"] == "False" and "non-integer" in row["error"]


def _lines() -> list[CaseRow]:
    return [
        CaseRow("lopa", 10.0, 20.0, 30.0, 0.5),
        CaseRow("astar", 9.0, 20.0, 29.0, 2.0),
        CaseRow("dijkstra", 9.0, 20.0, 29.0, 1.0),
        CaseRow("rrt", None, None, None, 0.1),  # failed fast: no bold time
    ]


def test_tables_bold_the_best_sum_and_time():
    md = render_markdown(case_table(_lines(), "t"))
    assert "| A* | 9.00 | 20.00 | **29.00** | 2.00 |" in md
    assert "| Dijkstra | 9.00 | 20.00 | **29.00** | 1.00 |" in md
    assert "| LOPA | 10.00 | 20.00 | 30.00 | **0.500** |" in md
    assert "| RRT | failed | failed | failed | 0.100 |" in md
    tex = render_tex(case_table(_lines(), "t"))
    assert r"$A^*$ & 9.00 & 20.00 & \textbf{29.00} & 2.00 \\" in tex
    assert r"LOPA & 10.00 & 20.00 & 30.00 & \textbf{0.500} \\" in tex
    assert r"\toprule" in tex and r"\bottomrule" in tex


def test_bootstrap_interval_is_seeded_and_brackets_the_mean():
    values = np.array([1.0, 1.02, 1.05, 1.1, 1.01])
    low, high = bootstrap_mean_ci(values, seed=3)
    assert low < values.mean() < high
    assert (low, high) == bootstrap_mean_ci(values, seed=3)
    assert np.isnan(bootstrap_mean_ci(np.array([]), seed=3)[0])


def test_store_round_trips_rows(tmp_path):
    store = RunStore(tmp_path)
    inputs = {"seed": 0, "params": {"weight": 2.0}}
    row = RunRow(
        "m", "q", "p", 0, True, 1.5, 2.25, 3.75, 3.75, 3.0, 1.25, 0.01, 7, 3, "", [[0, 0], [1, 1]], inputs
    )
    store.append(row)
    store.append(RunRow("m", "q", "bad", 0, False, optimum=3.0, error="why,\nwith a comma", inputs=inputs))
    again = RunStore(tmp_path)
    assert again.rows[row.key] == row
    assert again.rows["m", "q", "bad", 0].error == "why, with a comma"
    assert again.rows["m", "q", "bad", 0].inputs == inputs


@pytest.mark.slow
def test_dask_scheduler_gives_the_same_paths_as_serial(map_set, tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = run_benchmark(config(map_set, tmp_path / "serial", ("dijkstra", "astar")))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        on_dask = config(map_set, tmp_path / "dask", ("dijkstra", "astar"), workers=2)
        on_dask = BenchConfig(**{**on_dask.__dict__, "scheduler": cluster.scheduler_address})
        clustered = run_benchmark(on_dask)
    assert read_paths(serial) == read_paths(clustered)


def test_meta_paths_inside_the_checkout_are_relative(tmp_path):
    from bench.harness.meta import REPO_ROOT, portable_path

    weights = REPO_ROOT / "lopa" / "weights" / "lopa.safetensors"
    assert portable_path(weights) == "lopa/weights/lopa.safetensors"
    assert portable_path(tmp_path / "x.npz") == str((tmp_path / "x.npz").resolve())
