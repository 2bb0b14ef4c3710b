"""Issue 24's small things: ``--describe`` prints plain text, labels show only changed parameters,
and the ``lopa-bench`` console script dispatches to ``bench.run`` and ``bench.export``."""

from __future__ import annotations

from bench.console import main as console_main
from planners.registry import changed_params, describe_planner, plain_text


def test_describe_prints_plain_text_not_restructuredtext():
    assert plain_text("uses :class:`lopa.model.Q` and ``weight >= 1``, :func:`~a.b.run`") == (
        "uses lopa.model.Q and weight >= 1, run"
    )
    for name in ("lopa", "astar", "wastar"):
        assert "``" not in describe_planner(name) and ":class:" not in describe_planner(name)


def test_changed_params_keep_only_values_off_the_registered_defaults():
    assert changed_params("astar", {"weight": 2.0}) == {"weight": 2.0}
    assert changed_params("astar", {"weight": 1.0}) == {}
    assert changed_params("wastar", {"weight": 1.5}) == {}  # wastar's own default


def test_console_script_runs_bench_run_and_names_a_bad_command(capsys):
    assert console_main(["run", "--describe", "astar"]) == 0
    assert capsys.readouterr().out.startswith("astar: A*")
    assert console_main(["plan"]) == 2
    assert "unknown command 'plan'" in capsys.readouterr().err
    assert console_main([]) == 2
