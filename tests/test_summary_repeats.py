"""The summary's ratios are over solved queries: a query that failed in one repeat is a failure."""

from __future__ import annotations

import math

import pandas as pd

from bench.report.summary import summarize_planner


def test_a_query_failed_in_one_repeat_gives_no_ratio() -> None:
    rows = pd.DataFrame(
        {
            "map": ["m", "m", "m", "m"],
            "query": ["a", "a", "b", "b"],
            "planner": ["p"] * 4,
            "repeat": [0, 1, 0, 1],
            "success": [True, True, True, False],  # query b: the second repeat ran out of time
            "ratio": [1.10, 1.10, 1.50, math.nan],
            "optimum": [1.0] * 4,
            "time_s": [0.1, 0.1, 0.2, 60.0],
            "setup_s": [0.0] * 4,
            "expanded": [1, 1, 1, 1],
        }
    )
    line = summarize_planner(rows, "p")
    assert (line.n_success, line.n_reachable) == (1, 2)
    assert line.mean_ratio == 1.10  # query b's 1.50 does not count: b is not solved


def test_the_median_time_over_solved_queries_stands_beside_the_median_over_all() -> None:
    rows = pd.DataFrame(
        {
            "map": ["m"] * 3,
            "query": ["a", "b", "c"],
            "planner": ["p"] * 3,
            "repeat": [0, 0, 0],
            "success": [True, True, False],  # c ran to the time limit
            "ratio": [1.0, 1.0, math.nan],
            "optimum": [1.0] * 3,
            "time_s": [0.1, 0.3, 60.0],
            "setup_s": [0.0] * 3,
            "expanded": [1, 1, 1],
        }
    )
    line = summarize_planner(rows, "p")
    assert line.median_time_s == 0.3  # over a, b and c
    assert line.median_time_solved_s == 0.2  # over a and b
    none_solved = summarize_planner(rows.assign(success=False, ratio=math.nan), "p")
    assert math.isnan(none_solved.median_time_solved_s) and none_solved.median_time_s == 0.3
