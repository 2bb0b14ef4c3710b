"""Learned planners over training seeds: ``python -m bench.studies.seeds --out results/seeds``.

A trained network is one draw from its training recipe; an interval that resamples only queries
says how sure we are about *that* network, not about the recipe. This study evaluates every
training seed of each learned planner on the test families and judges claim C2 (LOPA's paths are
more global than LDQN's) with intervals that resample both.

Seeds. Seed 0 of a planner is its shipped weights (``lopa/weights/<planner>.safetensors``, named
explicitly, so a ``$LOPA_WEIGHTS``-style variable cannot stand in for them); seed
``k >= 1`` is ``SEEDS/<planner>/seed<k>/*.safetensors`` (one weights file with its ``.json``
sidecar, trained with the shipped weights' command and another ``--seed``, chosen on val the same
way). ``SEEDS`` defaults to ``results/seeds``.

Runs. Each (planner, seed) is one harness run (:func:`bench.run.execute`, ``--param
PLANNER.weights=FILE``) into ``OUT/runs/<planner>/seed<k>/``; a rerun resumes them
(``--retry-time-limits``: and computes again the rows that stopped at the time limit).

The value compared is a query's penalised ratio: Cost/optimum, capped at :data:`FAIL_RATIO`, and
:data:`FAIL_RATIO` for a failure, over the queries whose goal is reachable. ``straight`` is run
once beside the seeds (it has no weights) as the reference of the straight-line check.

Outputs in ``OUT``:

- ``seeds.{csv,tex,md}``: per planner and family, the number of seeds, which seeds had which
  training limits (from the weights' sidecars), the mean over seeds of the success rate, of the
  mean ratio on solved queries and of the penalised ratio, and each one's spread across seeds
  (lowest and highest seed);
- ``straight.{csv,tex,md}``: the straight-line check, each learned planner minus ``straight`` (which
  plans nothing) per family, marked where the family is one the planner trained on: an agent that
  does not beat the straight line on its own family has not learned to read terrain, and says
  nothing about globality;
- ``c2.{csv,tex,md}``: LOPA minus LDQN (the cloned pair and the DRL pair) per family and over all
  families, with a hierarchical bootstrap interval (:mod:`bench.report.paired`: each planner's
  seeds, then the shared queries), the verdict it supports with an equivalence margin (TOST) and
  whether it is seed-limited, and each planner's straight-line margin beside it;
- ``c2_success.{csv,tex,md}``: the same pairs on success alone (the success rates' difference with
  the same interval, and McNemar's exact test on the shipped weights, seed 0) and on the ratio of the
  queries every seed of both planners solved.

With ``--families RUN`` (``make families`` passes its run), ``RUN/families.{md,tex}`` are written
again with the seeds table under the families table, once seed 0 here is checked to have solved
RUN's queries as RUN did (RUN is only read: its rows, and its planners' labels from its
``meta.json``, so ``families.csv`` is written again byte for byte); the figures are left as they are.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from bench.harness.meta import portable_path
from bench.harness.records import read_rows
from bench.harness.runner import import_plugins
from bench.report.families import write_families
from bench.report.paired import EQUIVALENCE_MARGIN, Comparison, compare, mcnemar_p
from bench.report.seeds import FAIL_RATIO, SEEDS_COLUMNS, seeds_table
from bench.report.tables import Table, formatted_frame_table, labelled_methods, write_table
from bench.run import BenchConfig, execute
from lopa.evaluation.scores import penalised_ratios
from lopa.model.attention import ViewEncoding
from lopa.model.weights import sidecar_path
from lopa.planner.agents import WEIGHTS_DIR
from planners.registry import changed_params
from terrain.mapsets import load_map_set, shipped_sets
from terrain.plumbing.command import RESUME, OneLineParser, exit_status
from terrain.plumbing.errors import LopaBenchError
from terrain.plumbing.text import split_commas

FAMILY_TESTS = ("test", "rugged-test", "canyon-test", "real-test")
PAIRS = (("lopa", "ldqn"), ("lopa-drl", "ldqn-drl"))
"""C2's comparisons: LOPA against LDQN, cloned and trained the paper's way."""
REFERENCE = "straight"
"""The straight-line check's reference: the planner that plans nothing."""


class SeedsError(LopaBenchError):
    """The seeds study cannot run (missing weights, bad options)."""


@dataclass(frozen=True)
class SeedRun:
    """One planner's seed: the weights it is evaluated with."""

    planner: str
    seed: int
    weights: Path | None
    """``None`` for the reference, which has none."""


def find_seeds(planner: str, seeds_dir: Path) -> list[SeedRun]:
    """Seed 0 (the shipped weights) and every ``seeds_dir/<planner>/seed<k>/`` with one weights file."""
    found = [SeedRun(planner, 0, WEIGHTS_DIR / f"{planner}.safetensors")]  # the shipped file itself
    for folder in sorted((seeds_dir / planner).glob("seed*")):
        suffix = folder.name.removeprefix("seed")
        if not suffix.isdigit() or int(suffix) == 0:
            continue
        files = sorted(folder.glob("*.safetensors"))
        if len(files) != 1:
            raise SeedsError(f"{folder}: expected one .safetensors file, found {len(files)}")
        found.append(SeedRun(planner, int(suffix), files[0]))
    missing = [run.weights for run in found if not run.weights.is_file()]
    if missing:
        raise SeedsError(f"{missing[0]}: weights file not found")
    encodings = {run.seed: encoding_text(run.weights) for run in found}
    if len(set(encodings.values())) > 1:  # one recipe's seeds see the map alike, or they are not seeds
        listing = ", ".join(f"seed {k}: {e}" for k, e in encodings.items())
        raise SeedsError(
            f"{planner}: its seeds were trained on views of different encodings ({listing}); "
            "retrain them alike"
        )
    return found


def encoding_text(weights: Path) -> str:
    """The view encoding a weights file was trained with, from its sidecar, as text."""
    try:
        sidecar = json.loads(sidecar_path(weights).read_text())
    except (OSError, ValueError) as exc:
        raise SeedsError(f"{sidecar_path(weights)}: unreadable sidecar ({exc})") from exc
    encoding = ViewEncoding.from_sidecar(sidecar)
    return f"nogo={encoding.nogo}, terrain={encoding.terrain}"


def evaluate(
    runs: list[SeedRun], maps: str, out: Path, workers: int, queries: str = "all", retry: bool = False
) -> pd.DataFrame:
    """Run (or resume) each seed on ``maps``; one row per (planner, seed, family, map, query).
    ``retry``: compute again the stored rows that stopped at the time limit."""
    frames = [
        evaluate_weights(
            run.planner, run.weights, maps, out / "runs" / run.planner / f"seed{run.seed}", workers, queries,
            retry,
        ).assign(seed=run.seed)
        for run in runs
    ]  # fmt: skip
    return pd.concat(frames, ignore_index=True)


def evaluate_weights(
    planner: str,
    weights: Path | None,
    maps: str,
    folder: Path,
    workers: int,
    queries: str = "all",
    retry: bool = False,
) -> pd.DataFrame:
    """Run (or resume) ``planner`` with ``weights`` (``None``: a planner without) on ``maps`` into
    ``folder``; its rows with a ``family`` column (a family is a set, by its name)."""
    config = BenchConfig(
        maps=maps,
        planners=(planner,),
        queries=queries,
        out=folder,
        workers=workers,
        # every run names its file (relative to the checkout when inside it: no machine path)
        params=() if weights is None else ((planner, "weights", portable_path(weights)),),
        figures=False,
        retry_time_limits=retry,
        progress=False,
    )
    frames = [read_rows(where).assign(family=family) for family, where, _, _ in execute(config).sets]
    return pd.concat(frames, ignore_index=True)


def query_values(rows: pd.DataFrame) -> pd.DataFrame:
    """Per (planner, seed, family, map, query): success and penalised ratio, reachable queries only.

    Timing repeats of one query share a path, so the first repeat stands for the query."""
    rows = rows[np.isfinite(pd.to_numeric(rows["optimum"], errors="coerce"))]
    rows = rows.sort_values("repeat").drop_duplicates(["planner", "seed", "family", "map", "query"])
    success = rows["success"].astype(str).str.lower() == "true"
    ratio = pd.to_numeric(rows["ratio"], errors="coerce")
    value = penalised_ratios(success, ratio, FAIL_RATIO)
    return rows.assign(solved=success, value=value, ratio=ratio.where(success))


def training_budget(run: SeedRun) -> str:
    """A seed's training limits, from its weights' sidecar: DQN's episodes, or cloning's step and
    clock limits; ``*`` where the sidecar carries a training note (how the run really ended, such
    as a stop by hand before either limit)."""
    path = sidecar_path(run.weights)
    try:
        sidecar = json.loads(path.read_text())
        config = sidecar["config"]
        if config.get("episodes"):
            budget = f"DQN, {config['episodes']} episodes"
        else:
            budget = f"cloned, <= {config['max_steps']} steps, <= {config['time_budget_s'] / 60:.0f} min"
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SeedsError(f"{path}: no training budget in the weights' sidecar ({exc})") from exc
    return budget + ("*" if sidecar.get("training_note") else "")


def budgets(runs: list[SeedRun]) -> dict[str, str]:
    """Per planner, which seeds had which training limits: ``seeds 0, 1, 2: DQN, 5000 episodes``."""
    per_planner: dict[str, dict[str, list[int]]] = {}
    for run in runs:
        per_planner.setdefault(run.planner, {}).setdefault(training_budget(run), []).append(run.seed)
    return {
        planner: "; ".join(
            f"seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}: {budget}"
            for budget, seeds in found.items()
        )
        for planner, found in per_planner.items()
    }


def seed_table(values: pd.DataFrame, training: dict[str, str], straight: pd.DataFrame) -> pd.DataFrame:
    """Per planner and family: the mean over seeds of each seed's success, ratio and penalised ratio,
    and the lowest and highest seed; ``training``: each planner's budgets (:func:`budgets`);
    ``straight``: the straight-line check (:func:`straight_table`), whose margin and interval each
    row carries."""
    margins = straight.set_index(["planner", "family"])
    per_seed = values.groupby(["planner", "family", "seed"], sort=False).agg(
        success=("solved", "mean"), ratio=("ratio", "mean"), penalised=("value", "mean")
    )
    rows = []
    for (planner, family), seeds in per_seed.groupby(level=[0, 1], sort=False):
        row = {"planner": planner, "family": family, "seeds": len(seeds), "training": training[planner]}
        for column in ("success", "ratio", "penalised"):
            row[column] = seeds[column].mean()
            row[f"{column}_low"], row[f"{column}_high"] = seeds[column].min(), seeds[column].max()
        check = margins.loc[(planner, family)]
        row["minus_straight"], row["straight_low"], row["straight_high"] = check[
            ["difference", "ci_low", "ci_high"]
        ]
        rows.append(row)
    return pd.DataFrame(rows, columns=list(SEEDS_COLUMNS))


def _grid(values: pd.DataFrame, column: str = "value") -> pd.DataFrame:
    """``column`` per (planner, seed) row and (family, map, query) column."""
    return values.pivot_table(index=["planner", "seed"], columns=["family", "map", "query"], values=column)


def _seed_rows(grid: pd.DataFrame, planner: str, family: str, other: str) -> np.ndarray:
    """``planner``'s rows of ``grid`` (seeds x queries); an error where it lacks one of them."""
    rows = grid.loc[planner].to_numpy()
    if np.isnan(rows).any():
        raise SeedsError(f"c2: {planner} and {other} were not run on the same queries of {family}")
    return rows


def _families(values: pd.DataFrame) -> list[str]:
    return [*dict.fromkeys(values["family"]), "all"]


def _part(values: pd.DataFrame, family: str) -> pd.DataFrame:
    return values if family == "all" else values[values["family"] == family]


def own_families(runs: list[SeedRun]) -> dict[str, set[str]]:
    """Per learned planner, the test families of the sets its seed 0 trained on (its sidecar's
    ``train_sets``: ``train`` -> ``test``, ``rugged-train`` -> ``rugged-test``)."""
    own = {}
    for run in runs:
        if run.seed == 0 and run.weights is not None:
            sidecar = json.loads(sidecar_path(run.weights).read_text())
            trained = sidecar.get("train_sets") or _sets_of_manifest(sidecar.get("train_manifest_sha256"))
            own[run.planner] = {name.removesuffix("train") + "test" for name in trained}
    return own


def _sets_of_manifest(recorded: object) -> list[str]:
    """The shipped sets whose manifest has the sha256 a sidecar recorded (sidecars written before
    the DQN trainer recorded ``train_sets`` keep one manifest's sha256 as a string)."""
    if isinstance(recorded, dict):
        return list(recorded)
    return [name for name in shipped_sets() if load_map_set(name).manifest_sha256() == recorded]


def straight_table(values: pd.DataFrame, own: dict[str, set[str]]) -> pd.DataFrame:
    """Each learned planner minus :data:`REFERENCE` per family (and ``all``), hierarchical interval."""
    rows = []
    for planner in [p for p in dict.fromkeys(values["planner"]) if p != REFERENCE]:
        for family in _families(values):
            grid = _grid(_part(values, family))
            found = compare(
                _seed_rows(grid, planner, family, REFERENCE), _seed_rows(grid, REFERENCE, family, planner)
            )
            rows.append(
                {
                    "planner": planner, "family": family, "trained_on": family in own.get(planner, set()),
                    "seeds": len(grid.loc[planner]), "queries": grid.shape[1],
                    **_interval_fields(found), "verdict": found.verdict(planner, REFERENCE),
                }
            )  # fmt: skip
    return pd.DataFrame(rows)


def _interval_fields(found: Comparison) -> dict[str, float]:
    return {
        "difference": found.difference, "ci_low": found.low, "ci_high": found.high,
        "tost_low": found.tost_low, "tost_high": found.tost_high,
    }  # fmt: skip


def c2_table(values: pd.DataFrame, straight: pd.DataFrame | None = None) -> pd.DataFrame:
    """LOPA minus LDQN per pair of :data:`PAIRS` and family (and ``all``), with the hierarchical
    interval, the TOST verdict and (from ``straight``, :func:`straight_table`) each one's margin
    over the straight line on that family."""
    margins = {} if straight is None else {(r.planner, r.family): r.difference for r in straight.itertuples()}
    rows = []
    for first, second in PAIRS:
        if not {first, second} <= set(values["planner"]):
            continue
        for family in _families(values):
            grid = _grid(_part(values, family))
            a, b = _seed_rows(grid, first, family, second), _seed_rows(grid, second, family, first)
            found = compare(a, b)
            rows.append(
                {
                    "pair": f"{first} - {second}", "family": family, "seeds": f"{len(a)} / {len(b)}",
                    "queries": a.shape[1], **_interval_fields(found),
                    "verdict": found.verdict(first, second),
                    "first_minus_straight": margins.get((first, family), np.nan),
                    "second_minus_straight": margins.get((second, family), np.nan),
                }
            )  # fmt: skip
    return pd.DataFrame(rows)


def success_table(values: pd.DataFrame) -> pd.DataFrame:
    """Per pair and family: success rates and their difference (hierarchical interval), McNemar's
    exact p on seed 0, and the ratio difference over the queries every seed of both solved."""
    rows = []
    for first, second in PAIRS:
        if not {first, second} <= set(values["planner"]):
            continue
        for family in _families(values):
            part = _part(values, family).assign(solved=lambda f: f["solved"].astype(float))
            solved = _grid(part, "solved")
            a, b = _seed_rows(solved, first, family, second), _seed_rows(solved, second, family, first)
            success = compare(a, b)
            both = (a.min(axis=0) == 1) & (b.min(axis=0) == 1)  # every seed of both solved it
            ratios = _grid(part, "ratio").reindex(columns=solved.columns)  # a query no one solved has none
            ratio = (
                compare(ratios.loc[first].to_numpy()[:, both], ratios.loc[second].to_numpy()[:, both])
                if both.any()
                else None
            )
            rows.append(
                {
                    "pair": f"{first} - {second}", "family": family, "queries": a.shape[1],
                    "success_first": a.mean(), "success_second": b.mean(),
                    "success_difference": success.difference, "success_low": success.low,
                    "success_high": success.high,
                    "mcnemar_p_seed0": mcnemar_p(solved.loc[(first, 0)], solved.loc[(second, 0)]),
                    "both_solved": int(both.sum()),
                    "ratio_difference": ratio.difference if ratio else np.nan,
                    "ratio_low": ratio.low if ratio else np.nan,
                    "ratio_high": ratio.high if ratio else np.nan,
                }
            )  # fmt: skip
    return pd.DataFrame(rows)


def _signed(value: float) -> str:
    return "-" if np.isnan(value) else f"{value:+.4f}"


def straight_report(table: pd.DataFrame) -> Table:
    rows = [
        [row.planner, row.family, "yes" if row.trained_on else "", str(row.seeds), str(row.queries),
         f"{row.difference:+.4f}", f"[{row.ci_low:+.4f}, {row.ci_high:+.4f}]", row.verdict]
        for row in table.itertuples()
    ]  # fmt: skip
    columns = (
        "Planner",
        "Family",
        "Trained on",
        "Seeds",
        "Queries",
        "Minus straight",
        "95% interval",
        "Verdict",
    )
    return formatted_frame_table(
        table, columns, rows, "lllrrrrl",
        title="The straight-line check: each learned planner minus straight, penalised ratio",
        note=(
            "Negative means the planner's paths are cheaper than the straight line's (which plans "
            f"nothing; a failure counts {FAIL_RATIO:g}). Trained on: the family's train set was among the "
            "planner's training sets. Interval: hierarchical bootstrap over the planner's seeds and the "
            f"queries; equal means within +-{EQUIVALENCE_MARGIN:g} by TOST (the 90% interval inside the "
            "margin); seed-limited: the queries alone would resolve a difference, the seeds do not."
        ),
    )  # fmt: skip


def c2_report(table: pd.DataFrame) -> Table:
    rows = [
        [row.pair, row.family, row.seeds, str(row.queries), f"{row.difference:+.4f}",
         f"[{row.ci_low:+.4f}, {row.ci_high:+.4f}]", row.verdict,
         f"{_signed(row.first_minus_straight)} / {_signed(row.second_minus_straight)}"]
        for row in table.itertuples()
    ]  # fmt: skip
    columns = (
        "Pair",
        "Family",
        "Seeds",
        "Queries",
        "Difference",
        "95% interval",
        "Verdict",
        "Each minus straight",
    )
    return formatted_frame_table(
        table, columns, rows, "lllrrrlr",
        title="Claim C2 with the seed variance: LOPA minus LDQN, penalised ratio",
        note=(
            "Negative means LOPA's paths are cheaper. The interval is a hierarchical bootstrap: each "
            "planner's seeds resampled, then the queries (shared by both planners). Where no difference "
            f"is resolved, TOST at +-{EQUIVALENCE_MARGIN:g} says whether the two are equal or the data too "
            "few; seed-limited: the queries alone would resolve a difference, the seeds do not. Each minus "
            "straight: the two planners' mean margins over the straight line on the family (straight.md), "
            "negative where they beat it."
        ),
    )  # fmt: skip


def success_report(table: pd.DataFrame) -> Table:
    rows = [
        [row.pair, row.family, str(row.queries),
         f"{100 * row.success_first:.1f} / {100 * row.success_second:.1f}",
         f"{100 * row.success_difference:+.1f} [{100 * row.success_low:+.1f}, {100 * row.success_high:+.1f}]",
         f"{row.mcnemar_p_seed0:.3g}", str(row.both_solved),
         f"{row.ratio_difference:+.4f} [{row.ratio_low:+.4f}, {row.ratio_high:+.4f}]"]
        for row in table.itertuples()
    ]  # fmt: skip
    columns = (
        "Pair", "Family", "Queries", "Success %", "Difference, points [95%]", "McNemar p (seed 0)",
        "Solved by all", "Ratio difference there [95%]",
    )  # fmt: skip
    return formatted_frame_table(
        table, columns, rows, "llrrrrrr",
        title="Claim C2 on success alone, and on the ratio where both solve",
        note=(
            "Success %: mean over seeds, first / second planner of the pair. The difference's interval "
            "is the hierarchical bootstrap of c2.md; McNemar's exact test compares the shipped weights "
            "(seed 0) query by query. Solved by all: the queries that every seed of both planners solved; "
            "the ratio difference (first minus second, mean Cost/optimum) is over those alone."
        ),
    )  # fmt: skip


def run_study(
    out: Path,
    seeds_dir: Path,
    maps: str,
    planners: list[str],
    workers: int = 1,
    queries: str = "all",
    families: Path | None = None,
    retry: bool = False,
) -> list[Path]:
    """Evaluate every seed of ``planners`` on ``maps`` and write the two tables; with ``families``
    (a several-set bench.run folder), write its families report again with the seeds table under
    it (:func:`refresh_families`). Returns the files written."""
    runs = [run for planner in planners for run in find_seeds(planner, seeds_dir)]
    values = query_values(evaluate([*runs, SeedRun(REFERENCE, 0, None)], maps, out, workers, queries, retry))
    straight = straight_table(values, own_families(runs))
    learned = values[values["planner"] != REFERENCE]
    table, c2 = seed_table(learned, budgets(runs), straight), c2_table(values, straight)
    written = write_table(out, "seeds", seeds_table(table)) + write_table(
        out, "straight", straight_report(straight)
    )
    written += write_table(out, "c2", c2_report(c2)) + write_table(
        out, "c2_success", success_report(success_table(values))
    )
    if families is not None:
        written += refresh_families(families, learned, table, portable_path(out / "seeds.csv"))
    return written


def refresh_families(run: Path, values: pd.DataFrame, table: pd.DataFrame, source: str) -> list[Path]:
    """Write the families report of the several-set run ``run`` again, with the seeds ``table``
    under it, after checking that each planner's seed 0 here solved every query of ``run`` as
    ``run`` did, at the same ratio (both are the shipped weights: the block must speak of the
    networks the table above it measured)."""
    families = list(dict.fromkeys(table["family"]))
    try:  # the run's sets in its order, the options it ran with and its planners' parameters
        names = list(dict.fromkeys(pd.read_csv(run / "families.csv")["family"]))
        meta = json.loads((run / names[0] / "meta.json").read_text())
        options, params = meta["options"], {name: p["params"] for name, p in meta["planners"].items()}
    except (OSError, ValueError, KeyError, IndexError, TypeError) as exc:
        raise SeedsError(f"{run}: not a several-set bench.run folder ({exc})") from exc
    sets = [(name, read_rows(run / name)) for name in names]
    frames = dict(sets)
    for family in families:
        if family not in frames:
            raise SeedsError(f"{run}: has no set {family!r}, which the seeds table reports on")
    planners = list(dict.fromkeys(table["planner"]))
    theirs = pd.concat([frames[f].assign(family=f, seed=0) for f in families], ignore_index=True)
    theirs = query_values(theirs[theirs["planner"].isin(planners)])
    keys = ["planner", "family", "map", "query"]
    ours = values.loc[values["seed"] == 0, [*keys, "solved", "ratio"]]
    both = ours.merge(
        theirs[[*keys, "solved", "ratio"]], on=keys, how="outer", suffixes=("", "_run"), indicator=True
    )
    same_ratio = np.isclose(both["ratio"], both["ratio_run"], rtol=1e-9, atol=0.0, equal_nan=True)
    differ = both[(both["_merge"] != "both") | (both["solved"] != both["solved_run"]) | ~same_ratio]
    if len(differ):
        first = differ.iloc[0]
        raise SeedsError(
            f"{run}: {len(differ)} queries differ from this study's seed 0 (first: {first['planner']} on "
            f"{first['family']} {first['map']} {first['query']}); rerun one of them so both use the same "
            "weights on the same queries"
        )
    import_plugins(options["plugins"])  # a plug-in's planner has its defaults there
    with labelled_methods({name: changed_params(name, given) for name, given in params.items()}):
        return write_families(  # the families table as the run wrote it (its labels too), and the seeds
            run, sets, list(options["planners"]), seed=int(options["seed"]), figures=False,
            seeds=seeds_table(table, source),
        )  # fmt: skip


@exit_status(interrupted=RESUME)
def main(argv: list[str] | None = None) -> None:
    parser = OneLineParser(prog="python -m bench.studies.seeds", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output folder (runs are kept there)")
    parser.add_argument("--seeds", type=Path, default=Path("results/seeds"), help="folder of seeds k >= 1")
    parser.add_argument("--maps", default=",".join(FAMILY_TESTS), help="test sets, comma-separated")
    parser.add_argument("--planners", default="lopa,ldqn,lopa-drl,ldqn-drl", help="learned planners")
    parser.add_argument("--queries", default="all", help="query ids, as bench.run's --queries")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--families", type=Path, help="a several-set bench.run folder whose families.md gets the seeds table"
    )
    parser.add_argument(
        "--retry-time-limits", action="store_true", help="as bench.run's: compute stalled rows again"
    )
    args = parser.parse_args(argv)

    args.out.mkdir(parents=True, exist_ok=True)
    written = run_study(
        args.out, args.seeds, args.maps, split_commas(args.planners), args.workers, args.queries,
        families=args.families, retry=args.retry_time_limits,
    )  # fmt: skip
    for path in written:
        print(path)


if __name__ == "__main__":
    raise SystemExit(main())
