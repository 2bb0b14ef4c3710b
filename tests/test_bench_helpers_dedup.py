"""The small shared helpers of bench: a study option's choice check and a frame's formatted table."""

from __future__ import annotations

import pandas as pd

from bench.report.tables import formatted_frame_table
from bench.studies.cli import is_choice_of


def test_is_choice_of_wants_some_known_names_and_no_other() -> None:
    assert is_choice_of(["greedy"], {"greedy": {}, "expert": {}})
    assert is_choice_of(("lopa", "ldqn"), ("lopa", "ldqn", "dqn"))
    assert not is_choice_of([], ("lopa",))
    assert not is_choice_of(["lopa", "ppo"], ("lopa", "ldqn"))


def test_formatted_frame_table_shows_the_cells_and_keeps_the_frame_for_the_csv() -> None:
    frame = pd.DataFrame({"planner": ["astar", "lopa"], "ratio": [1.0, 1.0123456]})
    cells = [["A*", "1.00"], ["LOPA", "1.01"]]
    table = formatted_frame_table(frame, ("Method", "Ratio"), cells, "lr", title="T", note="N")
    assert (table.columns, table.cells, table.align) == (("Method", "Ratio"), cells, "lr")
    assert table.csv_columns == ("planner", "ratio")
    assert table.csv_rows == [["astar", 1.0], ["lopa", 1.0123456]]
    assert (table.title, table.note, table.bold) == ("T", "N", frozenset())
