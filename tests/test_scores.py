"""The penalised ratio and the combined val score that pick the shipped weights."""

from __future__ import annotations

import numpy as np
import pytest

from lopa.evaluation.rollout import EvalResult
from lopa.evaluation.scores import combined_score, penalised_ratios


def result(*ratios: float | None) -> EvalResult:
    """A val set's result with one query per ratio (``None``: a failed query)."""
    rows = [{"success": r is not None, **({} if r is None else {"ratio": r})} for r in ratios]
    solved = [r for r in ratios if r is not None]
    return EvalResult(len(rows), len(solved) / len(rows), float(np.mean(solved)) if solved else np.inf, rows)


def test_a_failure_counts_as_fail_ratio_and_a_detour_is_capped_there():
    ratios = penalised_ratios([True, False, True, False], [1.5, np.nan, 7.0, 1.0], fail_ratio=3.0)
    np.testing.assert_array_equal(ratios, [1.5, 3.0, 3.0, 3.0])
    assert result(1.2, None).penalised_ratio(3.0) == pytest.approx((2.1, 3.0))


def test_the_combined_score_is_the_mean_excess_plus_the_weighted_worst_excess():
    results = {"a": result(1.2, None), "b": result(5.0, 1.0)}  # penalised: [1.2, 3] and [3, 1]
    # mean(2.1, 2.0) - 1 + 0.1 * (mean(3, 3) - 1)
    assert combined_score(results, fail_ratio=3.0, worst_weight=0.1) == pytest.approx(1.25)
    assert combined_score({"a": result(1.0, 1.0)}, 3.0, 0.1) == 0.0  # optimal everywhere


def test_lower_is_better_fewer_failures_and_shorter_detours():
    worse = {"a": result(1.1, None)}
    assert combined_score({"a": result(1.1, 2.0)}, 3.0, 0.1) < combined_score(worse, 3.0, 0.1)
    shorter, longer = {"a": result(1.1, 1.2)}, {"a": result(1.1, 1.3)}
    assert combined_score(shorter, 3.0, 0.1) < combined_score(longer, 3.0, 0.1)
    with pytest.raises(ValueError, match="at least one"):
        combined_score({}, 3.0, 0.1)


def test_the_worst_excess_is_averaged_over_the_val_sets_not_the_largest():
    results = {"a": result(1.0, 2.0), "b": result(1.0, 1.0)}  # worsts 2 and 1, means 1.5 and 1
    # mean(1.5, 1) - 1 + 0.5 * (mean(2, 1) - 1): the largest worst would give 0.25 + 0.5 * 1
    assert combined_score(results, fail_ratio=3.0, worst_weight=0.5) == pytest.approx(0.5)


def test_a_val_set_without_queries_counts_as_failed_everywhere():
    empty = EvalResult(0, 0.0, np.inf, [])
    assert empty.penalised_ratio(4.0) == (4.0, 4.0)
    # mean(4, 1) - 1 + 0.1 * (mean(4, 1) - 1)
    assert combined_score({"a": empty, "b": result(1.0)}, 4.0, 0.1) == pytest.approx(1.5 + 0.15)
