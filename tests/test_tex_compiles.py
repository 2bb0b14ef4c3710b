"""Every ``.tex`` table the canonical runs write compiles with pdflatex (booktabs, default OT1 fonts).

The tables are redrawn by the current code from the committed rows of ``results/`` (families,
test_all, scaling) into a temporary folder and compiled in one document; skipped where no
pdflatex is installed (Debian: ``apt-get install texlive-latex-recommended``).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest

from bench.report.families import write_families
from bench.report.paper import write_comparison
from bench.report.summary import write_summary
from bench.report.tables import write_case_tables, write_table
from bench.studies.scaling import fit_growth, fit_table

RESULTS = Path(__file__).resolve().parents[1] / "results"
FAMILY_SETS = ("test", "rugged-test", "canyon-test", "real-test")

pytestmark = pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex is not installed")


def committed_runs(folder: Path) -> tuple[pd.DataFrame, list[str]]:
    """A canonical run's rows and its planners, in the order its command gave them."""
    runs = pd.read_csv(folder / "runs.csv", dtype={"map": str, "query": str, "planner": str})
    command = json.loads((folder / "meta.json").read_text())["command"]
    planners = command[command.index("--planners") + 1].split(",")
    return runs, planners


def write_canonical_tables(out: Path) -> list[Path]:
    """Every table the canonical runs write, redrawn from their committed rows under ``out``."""
    written = []
    sets = []
    for name in FAMILY_SETS:
        runs, planners = committed_runs(RESULTS / "families" / name)
        sets.append((name, runs))
        written += write_case_tables(runs, planners, out / name)
        written += write_summary(runs, planners, out / name)
        if name == "test":
            written += write_comparison(runs, planners, out / name)
    written += write_families(out, sets, planners, figures=False)
    runs, planners = committed_runs(RESULTS / "test_all")
    written += write_case_tables(runs, planners, out / "test_all")
    written += write_summary(runs, planners, out / "test_all")
    written += write_comparison(runs, planners, out / "test_all")
    scaling = pd.read_csv(RESULTS / "scaling" / "scaling.csv")
    fits = [fit for p in scaling["planner"].unique() if (fit := fit_growth(scaling, p)) is not None]
    sides = (float(scaling["side"].min()), float(scaling["side"].max()))
    written += write_table(out / "scaling", "scaling_fit", fit_table(fits, sides))
    return [path for path in written if path.suffix == ".tex"]


def test_every_canonical_table_compiles_with_pdflatex(tmp_path):
    tables = write_canonical_tables(tmp_path / "tables")
    assert len(tables) == 17  # 2 x (4 cases, summary, paper_vs_ours), 3 summaries, families, scaling_fit
    body = "\n\\clearpage\n".join(rf"\input{{{path.as_posix()}}}" for path in tables)
    document = tmp_path / "all.tex"
    document.write_text(
        "\\documentclass{article}\n\\usepackage{booktabs}\n\\usepackage[margin=1cm,landscape]{geometry}\n"
        f"\\begin{{document}}\n{body}\n\\end{{document}}\n"
    )
    done = subprocess.run(
        ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", document.name],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:]
    log = (tmp_path / "all.log").read_text(errors="replace")
    assert "Missing character" not in log
    assert (tmp_path / "all.pdf").stat().st_size > 0
