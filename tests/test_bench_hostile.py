"""The harness against a hostile user: a planner's children, huge messages, no-go queries,
early Ctrl-C, changed plug-in code and hand edits, non-numbers, planners that print."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import one_error_line
from test_bench_inputs import REPO, _alive, cli, rows

from bench.run import BenchConfig, main, run_benchmark
from planners.base import Planner
from planners.registry import get_planner, register_planner
from terrain.maps import TerrainMap
from terrain.mapsets import Query, write_map_set

CLASSICAL = ("planners.dijkstra", "planners.astar")
HUGE = 5_000_000


@register_planner("test_huge_error")
class HugeErrorPlanner(Planner):
    def solve(self, problem):
        raise RuntimeError("x" * HUGE)


@register_planner("test_prints")
class PrintingPlanner(Planner):
    """Prints 1 MB (Python's stdout, C-level fd 1 and stderr), then returns Dijkstra's path."""

    def solve(self, problem):
        print("chatter " * 65536)
        os.write(1, b"from C " * 16384)
        print("to stderr, the end of it all", file=sys.stderr)
        return get_planner("dijkstra").solve(problem)


def plugin(folder: Path, name: str, body: str) -> str:
    """Write a plug-in module ``name`` into ``folder`` (on PYTHONPATH for subprocesses); its name."""
    (folder / f"{name}.py").write_text(
        "import os, sys, time\nfrom planners.base import Planner\nfrom planners.registry import get_planner, "
        "register_planner\n" + body
    )
    return name


def env_with(folder: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(REPO)])}


def bench_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "bench.run", *cli(*args)]


def wait_for(check, seconds: float) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if check():
            return True
        time.sleep(0.05)
    return False


# ------------------------------------------------------------------ 1. a planner's children


def test_a_forking_planners_children_end_with_it_and_the_next_run_starts(tiny, tmp_path):
    child_pid = tmp_path / "child.pid"
    plugin(tmp_path, "forker", (
        "@register_planner('test_forks')\n"
        "class Forks(Planner):\n"
        "    def solve(self, problem):\n"
        "        if os.fork() == 0:\n"
        f"            open({str(child_pid)!r}, 'w').write(str(os.getpid()))\n"
        "            time.sleep(60)\n"
        "            os._exit(0)\n"
        "        time.sleep(3600)\n"
    ))  # fmt: skip
    out = tmp_path / "out"

    def run(planners: str) -> subprocess.CompletedProcess:
        command = bench_command("--maps", str(tiny), "--planners", planners, "--queries", "q1",
                                "--plugin", "forker", "--time-limit", "0.5", "--out", str(out))  # fmt: skip
        # stdout is a pipe, as in `bench.run ... | grep`: it must close when the run ends
        return subprocess.run(command, cwd=REPO, env=env_with(tmp_path), capture_output=True, timeout=40)

    try:
        done = run("test_forks")
        assert done.returncode == 0, done.stderr
        assert all("time limit" in row["error"] for row in rows(out))
        assert wait_for(lambda: not _alive(int(child_pid.read_text())), 5)
        again = run("test_forks,dijkstra")  # the folder's lock is free
        assert again.returncode == 0, again.stderr
    finally:
        if child_pid.exists() and _alive(int(child_pid.read_text())):
            os.kill(int(child_pid.read_text()), signal.SIGKILL)


def hold_lock_for_a_dead_owner(folder: Path) -> subprocess.Popen:
    """An orphan of a killed run: holds the folder's lock, while the file names the dead run."""
    from bench.harness.records import LOCK_FILE

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True)
    holder = subprocess.Popen(  # an orphan of a killed run: holds the lock, the file names the dead run
        [sys.executable, "-c", "import fcntl, sys, time; f = open(sys.argv[1], 'a+'); "
         "fcntl.flock(f, fcntl.LOCK_EX); f.truncate(0); f.write(sys.argv[2]); f.flush(); "
         "print(1, flush=True); time.sleep(60)", str(folder / LOCK_FILE), dead.stdout.decode().strip()],
        stdout=subprocess.PIPE,
    )  # fmt: skip
    assert holder.stdout.readline() == b"1\n"
    return holder


def test_a_lock_held_for_a_dead_owner_is_taken_over_with_a_notice(tmp_path, capsys):
    from bench.harness.records import LOCK_FILE, FolderLock

    holder = hold_lock_for_a_dead_owner(tmp_path)
    try:
        lock = FolderLock(tmp_path)
        notice = capsys.readouterr().err
        assert notice.count("\n") == 1 and "taking over the lock" in notice, notice
        assert (tmp_path / LOCK_FILE).read_text() == str(os.getpid())
        second = subprocess.run(  # and it is ours now
            [sys.executable, "-c", "import sys; from bench.harness.records import FolderLock; "
             "FolderLock(sys.argv[1])", str(tmp_path)],
            cwd=REPO, capture_output=True, text=True,
        )  # fmt: skip
        assert second.returncode != 0 and f"(pid {os.getpid()}) is writing there" in second.stderr
        lock.release()
    finally:
        holder.kill()
        holder.wait()


def test_a_failed_take_over_leaves_no_temporary_file(tmp_path, monkeypatch):
    from bench.harness import records

    holder = hold_lock_for_a_dead_owner(tmp_path)
    try:

        def refuse(*args: object) -> None:
            raise OSError("read-only file system")

        monkeypatch.setattr(records.os, "replace", refuse)
        with pytest.raises(OSError, match="read-only"):
            records.FolderLock(tmp_path)
        assert not list(tmp_path.glob("*.tmp"))
    finally:
        holder.kill()
        holder.wait()


# ------------------------------------------------------------------ 2. a huge error message


def test_a_huge_error_message_is_capped_and_the_folder_resumes(tiny, tmp_path):
    from bench.harness.records import ERROR_MAX_CHARS

    config = BenchConfig(maps=str(tiny), planners=("test_huge_error",), queries="q1", out=tmp_path / "out",
                         plugins=CLASSICAL, figures=False, progress=False)  # fmt: skip
    out = run_benchmark(config)
    (error,) = {row["error"] for row in rows(out)}
    assert error.startswith("planner raised RuntimeError: xxx") and len(error) <= ERROR_MAX_CHARS
    assert error.endswith(f"... ({HUGE + 29 + len(' (at test_bench_hostile.py:30)')} characters in all)")
    assert run_benchmark(config) == out  # the reader takes the folder back


def test_an_over_long_cell_is_read_not_a_csv_traceback(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(cli("--maps", str(tiny), "--planners", "dijkstra", "--queries", "q1", "--out", str(out))) == 0
    runs = out / "runs.csv"
    runs.write_text(runs.read_text().replace("dijkstra,0,True", "dijkstra,0,True" + "9" * 200_000, 1))
    capsys.readouterr()
    assert main(cli("--maps", str(tiny), "--planners", "dijkstra", "--queries", "q1", "--out", str(out))) == 2
    assert "runs.csv" in one_error_line(capsys)


# ------------------------------------------------------------------ 4. a no-go start or goal


def test_a_query_on_a_no_go_cell_is_refused_before_work(tmp_path, capsys):
    nogo = np.zeros((12, 12), dtype=bool)
    nogo[5, 5] = True
    terrain = TerrainMap(np.zeros((12, 12)), 100.0, name="m", nogo=nogo)
    root = write_map_set(tmp_path / "set", [terrain], [Query("m", "q1", (0, 0), (11, 11))])
    queries = root / "queries.csv"
    queries.write_text(queries.read_text().replace("11,11", "5,5"))  # by hand: the goal is in the lake
    out = tmp_path / "out"
    assert main(cli("--maps", str(root), "--planners", "dijkstra", "--out", str(out))) == 2
    error = one_error_line(capsys)
    assert "queries.csv" in error and "'q1'" in error and "goal (5, 5) is a no-go cell" in error
    assert not (out / "runs.csv").exists()


# ------------------------------------------------------------------ 5. Ctrl-C while importing


def test_ctrl_c_while_the_modules_import_is_one_line(tiny, tmp_path):
    command = bench_command("--maps", str(tiny), "--planners", "dijkstra", "--out", str(tmp_path / "out"))
    harness = subprocess.Popen(command, cwd=REPO, env=env_with(tmp_path), stderr=subprocess.PIPE, text=True)
    maps = Path(f"/proc/{harness.pid}/maps")
    # numpy's core loaded: bench.run has begun its imports (pandas, matplotlib, the planners follow)
    wait_for(lambda: "_multiarray_umath" in maps.read_text() if maps.exists() else False, 20)
    harness.send_signal(signal.SIGINT)
    _, err = harness.communicate(timeout=30)
    assert harness.returncode == 130
    assert "Traceback" not in err and err.count("\n") == 1, err


# ------------------------------------------------------------------ 6. what a resume must see


def test_a_plugins_changed_source_is_not_resumed(tiny, tmp_path):
    body = "@register_planner('test_plugged')\nclass P(Planner):\n    def solve(self, problem):\n" \
           "        return get_planner('dijkstra').solve(problem)\n"  # fmt: skip
    plugin(tmp_path, "plugged", body)
    command = bench_command("--maps", str(tiny), "--planners", "test_plugged", "--queries", "q1",
                            "--plugin", "plugged", "--out", str(tmp_path / "out"))  # fmt: skip
    first = subprocess.run(command, cwd=REPO, env=env_with(tmp_path), capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    plugin(tmp_path, "plugged", body + "# a fix, same name, same parameters\n")
    again = subprocess.run(command, cwd=REPO, env=env_with(tmp_path), capture_output=True, text=True)
    assert again.returncode == 2
    assert "planner test_plugged's source file plugged.py changed" in again.stderr


def test_a_learned_planner_names_its_weights_sidecar():
    files = {Path(path).name for path in get_planner("lopa").model_files()}
    assert files == {"lopa.safetensors", "lopa.json"}


def test_hand_edits_to_the_rows_are_refused_and_named(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    args = cli("--maps", str(tiny), "--planners", "dijkstra", "--out", str(out))
    assert main(args) == 0
    runs = out / "runs.csv"
    lines = runs.read_text().splitlines(keepends=True)
    edited = lines[2].split(",")
    edited[8] = str(float(edited[8]) * 0.5)  # a cheaper cost than the planner found
    runs.write_text("".join([*lines[:2], ",".join(edited), *lines[3:]]))
    capsys.readouterr()
    assert main(args) == 2
    error = one_error_line(capsys)
    assert "1 of 4 rows differ from what the harness wrote" in error
    assert f"map {edited[0]}, query {edited[1]}, planner dijkstra, repeat 0" in error
    runs.write_text("".join([*lines, lines[1]]))  # the first row twice: which one would count?
    assert main(args) == 2
    assert "lines 2 and 6 hold the same row" in one_error_line(capsys)


def test_an_edited_path_is_refused_on_resume(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    args = cli("--maps", str(tiny), "--planners", "dijkstra", "--queries", "q1", "--out", str(out))
    assert main(args) == 0
    paths = out / "paths.jsonl"
    lines = paths.read_text().splitlines(keepends=True)
    record = json.loads(lines[0])
    record["path"][1][1] += 1  # one cell of the first row's path, by hand
    paths.write_text("".join([json.dumps(record) + "\n", *lines[1:]]))
    capsys.readouterr()
    assert main(args) == 2
    error = one_error_line(capsys)
    assert "1 of 2 rows differ from what the harness wrote" in error, error
    assert f"map {record['map']}, query q1, planner dijkstra, repeat 0" in error


# ------------------------------------------------------------------ 7. values that are not numbers


@pytest.mark.parametrize("value", ["inf", "nan", "-inf"])
def test_non_finite_parameter_values_are_refused(tiny, tmp_path, capsys, value):
    out = tmp_path / "out"
    param = f"astar.weight={value}"
    args = cli("--maps", str(tiny), "--planners", "astar", "--param", param, "--out", str(out))
    assert main(args) == 2
    assert "is not a finite number" in one_error_line(capsys)
    assert not (out / "meta.json").exists()


def test_an_unreachable_scheduler_is_refused_quickly_and_writes_nothing(tiny, tmp_path, capsys):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    started = time.monotonic()
    scheduler = "tcp://127.0.0.1:1"
    args = cli("--maps", str(tiny), "--planners", "dijkstra", "--scheduler", scheduler, "--out", str(out))
    assert main(args) == 2
    assert time.monotonic() - started < 15
    assert "--scheduler tcp://127.0.0.1:1: cannot reach a dask scheduler" in one_error_line(capsys)
    assert not (out / "meta.json").exists()


# ------------------------------------------------------------------ 8. a planner that prints


def test_what_a_planner_prints_stays_with_its_row_not_in_the_harness_output(tiny, tmp_path, capfd):
    config = BenchConfig(maps=str(tiny), planners=("test_prints", "dijkstra"), queries="q1",
                         out=tmp_path / "out", plugins=CLASSICAL, figures=False, progress=False)  # fmt: skip
    out = run_benchmark(config)
    printed = capfd.readouterr()
    assert "chatter" not in printed.out + printed.err and "from C" not in printed.out + printed.err
    records = [json.loads(line) for line in (out / "output.jsonl").read_text().splitlines()]
    assert [(r["query"], r["planner"]) for r in records] == [("q1", "test_prints")] * 2  # maps a and b
    assert all(r["output"].endswith("to stderr, the end of it all\n") for r in records)
    assert all(len(r["output"].encode()) <= 4096 for r in records)
    assert all(row["success"] == "True" for row in rows(out))


# ------------------------------------------------------------------ a stall of the machine


@register_planner("test_stalls_while_marked")
class StallingPlanner(Planner):
    """Dijkstra's path, but first a stall while the file named by ``$LOPA_TEST_STALL`` exists."""

    def solve(self, problem):
        while Path(os.environ["LOPA_TEST_STALL"]).exists():
            time.sleep(0.05)
        return get_planner("dijkstra").solve(problem)


def test_rows_stopped_at_the_time_limit_are_computed_again_when_asked(tiny, tmp_path, monkeypatch, capsys):
    marker = tmp_path / "stall"
    marker.touch()
    monkeypatch.setenv("LOPA_TEST_STALL", str(marker))
    config = BenchConfig(maps=str(tiny), planners=("test_stalls_while_marked", "dijkstra"), queries="q1",
                         out=tmp_path / "out", time_limit=0.5, plugins=CLASSICAL, figures=False,
                         progress=False)  # fmt: skip
    out = run_benchmark(config)

    def stalling() -> list[dict[str, str]]:
        return [r for r in rows(out) if r["planner"] == "test_stalls_while_marked"]

    stalled = stalling()
    assert len(stalled) == 2 and all(r["error"].startswith("time limit: ") for r in stalled)
    dijkstra = {(r["map"], r["query"]): r for r in rows(out) if r["planner"] == "dijkstra"}
    marker.unlink()
    run_benchmark(config)  # a plain resume keeps what is stored
    assert stalling() == stalled
    run_benchmark(replace(config, planners=("dijkstra",), retry_time_limits=True))
    assert stalling() == stalled  # a retry forgets only the rows it will compute again
    capsys.readouterr()
    run_benchmark(replace(config, retry_time_limits=True))
    assert "2 rows stopped at the time limit; computing them again" in capsys.readouterr().out
    again = {(r["map"], r["query"]): r for r in stalling()}
    assert all(r["success"] == "True" and not r["error"] for r in again.values())
    assert {k: r["cost"] for k, r in again.items()} == {k: r["cost"] for k, r in dijkstra.items()}
    assert {(r["map"], r["query"]) for r in rows(out) if r["planner"] == "dijkstra"} == set(dijkstra)


def test_a_retry_of_some_queries_keeps_the_time_limit_rows_of_the_others(tiny, tmp_path, capsys):
    config = BenchConfig(maps=str(tiny), planners=("dijkstra",), out=tmp_path / "out", time_limit=1e-9,
                         plugins=CLASSICAL, figures=False, progress=False)  # fmt: skip
    out = run_benchmark(config)  # every row answers after the limit
    before = {(r["map"], r["query"]): r for r in rows(out)}
    assert len(before) == 4 and all(r["error"].startswith("time limit: ") for r in before.values())
    capsys.readouterr()
    run_benchmark(replace(config, queries="q1", retry_time_limits=True))
    assert "2 rows stopped at the time limit; computing them again" in capsys.readouterr().out
    after = {(r["map"], r["query"]): r for r in rows(out)}
    assert set(after) == set(before)
    assert [after[m, "q2"] for m in "ab"] == [before[m, "q2"] for m in "ab"]  # not named: untouched
    meta = json.loads((out / "meta.json").read_text())
    assert (meta["rows_resumed"], meta["rows_computed"]) == (2, 2)
