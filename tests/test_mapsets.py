"""Map-set folders and the shipped train/val/test sets (contract section 3)."""

import hashlib
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from terrain.graph import cost_to_go
from terrain.mapsets import (
    SHIPPED_SETS_DIR,
    MapSet,
    Query,
    load_map_set,
    shipped_sets,
    write_map_set,
)
from terrain.mapsets.__main__ import main
from terrain.mapsets.families import SHIPPED_RECIPES, build_shipped_sets
from terrain.plumbing.errors import ManifestError, QueryError

CASES = ["case1", "case2", "case3", "case4"]


def generated_files(root) -> set[str]:
    path = root / "generated.json"
    return set(json.loads(path.read_text())) if path.exists() else set()


def distance_m(terrain, q: Query) -> float:
    return terrain.cell_size * float(np.hypot(q.start[0] - q.goal[0], q.start[1] - q.goal[1]))


GENERATED = [f"{family}{part}" for family in ("", "rugged-", "canyon-") for part in ("train", "val", "test")]


def test_shipped_sets_load():
    assert set(GENERATED) <= set(shipped_sets())
    for name in GENERATED:
        n_maps = {"train": 50, "val": 10, "test": 20}[name.split("-")[-1]]
        map_set = load_map_set(name)
        assert map_set.name == name and map_set.root == SHIPPED_SETS_DIR / name
        assert len(map_set.map_names()) == n_maps
        for map_name in map_set.map_names():
            terrain = map_set.load(map_name)
            assert terrain.name == map_name and terrain.shape == (100, 100) and terrain.cell_size == 100.0
        assert map_set.load(map_set.map_names()[0]) is map_set.load(map_set.map_names()[0])  # cached


def test_manifest_hashes_match_the_files():
    for name in shipped_sets():
        map_set = load_map_set(name)
        hashes = map_set.file_hashes()
        assert len(hashes) == len(map_set.map_names())
        generated = generated_files(map_set.root)
        for file_name, digest in hashes.items():
            if file_name in generated:  # made on first use, not committed
                assert not (map_set.root / file_name).exists()
                continue
            assert hashlib.sha256((map_set.root / file_name).read_bytes()).hexdigest() == digest
        manifest_bytes = (map_set.root / "manifest.csv").read_bytes()
        assert map_set.manifest_sha256() == hashlib.sha256(manifest_bytes).hexdigest()


def test_tampered_map_is_caught(tmp_path):
    copy = shutil.copytree(SHIPPED_SETS_DIR / "val", tmp_path / "val")
    target = copy / "val_003.npz"
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0xFF
    target.write_bytes(bytes(data))
    map_set = load_map_set(copy)
    map_set.load("val_002")  # the others are fine
    with pytest.raises(ManifestError, match=r"val_003.npz: sha256 .* does not match"):
        map_set.load("val_003")


@pytest.mark.parametrize("family", ["", "rugged-", "canyon-"])
def test_held_out_maps_are_new_and_seeds_disjoint(family):
    sets = {part: load_map_set(family + part) for part in ("train", "val", "test")}
    seeds = {name: {s.load(m).metadata["seed"] for m in s.map_names()} for name, s in sets.items()}
    assert not seeds["train"] & seeds["val"] and not seeds["train"] & seeds["test"]
    assert not seeds["val"] & seeds["test"]
    train_maps = [sets["train"].load(m).elevation for m in sets["train"].map_names()]
    for name in ("val", "test"):
        for m in sets[name].map_names():
            z = sets[name].load(m).elevation
            assert not any(np.array_equal(z, t) for t in train_maps), m


def test_family_seeds_are_disjoint():
    seeds = [set(range(r.first_seed, r.first_seed + r.n_maps)) for r in SHIPPED_RECIPES]
    assert sum(len(s) for s in seeds) == len(set().union(*seeds))


def test_test_queries_follow_the_recipe():
    test = load_map_set("test")
    cases = test.queries_for(",".join(CASES))
    assert [q.query for q in cases] == CASES
    assert len({q.map for q in cases}) == 4
    for q in cases:
        assert 7000.0 <= distance_m(test.load(q.map), q) <= 9000.0
    for map_name in test.map_names():
        terrain = test.load(map_name)
        others = [q for q in test.queries if q.map == map_name and q.query not in CASES]
        assert len(others) >= 5
        for q in others + [c for c in cases if c.map == map_name]:
            assert distance_m(terrain, q) >= 5000.0
            assert np.isfinite(cost_to_go(terrain, q.goal)[q.start]), q


@pytest.mark.parametrize("name", [n for n in GENERATED if not n.endswith("test")])
def test_train_and_val_queries(name):
    map_set = load_map_set(name)
    for map_name in map_set.map_names():
        mine = [q for q in map_set.queries if q.map == map_name]
        assert [q.query for q in mine] == ["q0", "q1", "q2", "q3", "q4"]
        assert all(distance_m(map_set.load(map_name), q) >= 5000.0 for q in mine)


@pytest.mark.parametrize(
    "names", [["train", "val", "test"], pytest.param(GENERATED[3:], marks=pytest.mark.slow)]
)
def test_rebuild_reproduces_the_shipped_files(tmp_path, names):
    build_shipped_sets(tmp_path, names)
    for name in names:
        shipped = sorted(p.name for p in (SHIPPED_SETS_DIR / name).iterdir())
        assert sorted(p.name for p in (tmp_path / name).iterdir()) == shipped
        for file_name in shipped:
            assert (tmp_path / name / file_name).read_bytes() == (
                SHIPPED_SETS_DIR / name / file_name
            ).read_bytes()


def test_write_map_set_is_sorted_and_deterministic(tiny, tmp_path):
    lines = (tiny / "queries.csv").read_text().splitlines()
    assert lines == [
        "map,query,start_row,start_col,goal_row,goal_col",
        "a,q1,1,1,14,13",
        "a,q2,14,2,2,12",
        "b,q1,0,0,15,15",
        "b,q2,15,0,3,9",
    ]
    manifest = (tiny / "manifest.csv").read_bytes()
    assert manifest.startswith(b"map,file,rows,cols,cell_size,sha256\na,a.npz,16,16,100.0,")
    assert b"\r" not in manifest
    map_set = MapSet(tiny)
    again = write_map_set(
        tmp_path / "again", [map_set.load("b"), map_set.load("a")], list(reversed(map_set.queries))
    )
    assert (again / "manifest.csv").read_bytes() == manifest
    assert (again / "queries.csv").read_bytes() == (tiny / "queries.csv").read_bytes()


def test_load_map_set_by_path_and_name(tiny):
    assert load_map_set(tiny).name == "tiny"
    assert load_map_set(str(tiny) + "/").map_names() == ["a", "b"]
    assert load_map_set("test/").name == "test"
    with pytest.raises(ManifestError, match=r"nowhere: no such map-set folder .*shipped: .*test, train, val"):
        load_map_set("nowhere")


def test_queries_for(tiny):
    queries = tiny / "queries.csv"
    queries.write_text(queries.read_text() + "a,q3,2,2,5,5\n")  # an id of one map only
    map_set = load_map_set(tiny)
    assert [(q.map, q.query) for q in map_set.queries_for("q3")] == [("a", "q3")]
    assert map_set.queries_for("all") == map_set.queries
    assert [(q.map, q.query) for q in map_set.queries_for("q1")] == [("a", "q1"), ("b", "q1")]
    assert [(q.map, q.query) for q in map_set.queries_for(["q2"])] == [("a", "q2"), ("b", "q2")]
    assert map_set.queries_for(" q1 , q2 , q3 ") == map_set.queries
    with pytest.raises(QueryError, match=r"unknown query ids \['zz'\].*has: q1, q2, q3"):
        map_set.queries_for("q1,zz")


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("a,x,0,0,16,0", r"row 6: goal \(16, 0\) of query 'x' is outside the 16x16 map"),
        ("a,x,-1,0,3,3", r"row 6: start \(-1, 0\) .* outside"),
        ("a,x,4,4,4,4", "row 6: query 'x' has start == goal"),
        ("a,x,a,0,3,3", "row 6: start and goal must be integer cells"),
        ("m9,x,0,0,3,3", "row 6: map 'm9' is not in the manifest"),
        ("a,q1,1,1,3,3", "row 6: query id 'q1' is repeated"),
    ],
)
def test_bad_queries_name_the_file(tiny, row, message):
    path = tiny / "queries.csv"
    path.write_text(path.read_text() + row + "\n")
    with pytest.raises(QueryError, match=message) as info:
        load_map_set(tiny)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("file_name", "text", "message"),
    [
        ("manifest.csv", "map,file\n", "header must be map,file,rows,cols,cell_size,sha256"),
        ("manifest.csv", "map,file,rows,cols,cell_size,sha256\na,a.npz,ten,16,100.0,ab\n", "row 2"),
        ("manifest.csv", "map,file,rows,cols,cell_size,sha256\n", "lists no maps"),
        ("queries.csv", "map,query\na,q1\n", "header must be"),
        ("queries.csv", "map,query,start_row,start_col,goal_row,goal_col\na,q1,1\n", "row 2 has 3 fields"),
    ],
)
def test_malformed_files(tiny, file_name, text, message):
    (tiny / file_name).write_text(text)
    with pytest.raises(ManifestError, match=message) as info:
        load_map_set(tiny)
    assert str(tiny / file_name) in str(info.value)


def test_missing_files(tiny):
    (tiny / "b.npz").unlink()
    with pytest.raises(ManifestError, match="b.npz: listed in .* but missing"):
        load_map_set(tiny).load("b")
    (tiny / "queries.csv").unlink()
    with pytest.raises(ManifestError, match="queries.csv: missing"):
        load_map_set(tiny)


def test_summary_command(tiny, capsys):
    assert main(["summary", str(tiny)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [c.strip() for c in out[0].strip("|").split("|")] == [
        "set",
        "maps",
        "size",
        "queries",
        "relief_m",
        "past_braking",
        "past_limit",
        "nogo",
        "straight_blocked",
        "straight_ratio",
        "straight_hard",
        "unreachable",
    ]
    assert [c.strip() for c in out[2].strip("|").split("|")][:5] == ["tiny", "2", "16x16x100m", "4", "15"]
    assert main(["summary", "--sets", f"{tiny},{tiny}"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 4


def test_cli_error_is_one_line_and_exit_2(capsys):
    assert main(["summary", "no_such_set"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith(
        "error: no_such_set: no such map-set folder"
    )


def test_cli_as_a_module_exits_2(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "terrain.mapsets", "summary", str(tmp_path / "absent")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.strip().startswith("error:") and len(result.stderr.strip().splitlines()) == 1


def test_move_slopes_of_a_ramp():
    from terrain.maps import TerrainMap
    from terrain.mapsets.difficulty import move_slopes

    ramp = TerrainMap(np.tile(np.arange(4) * 10.0, (3, 1)), 100.0)  # 10 m per column
    slopes = np.sort(move_slopes(ramp))
    # 8 N-S moves (flat), 9 E-W moves (0.1), 12 diagonals (10 / 141.4 m)
    expected = np.sort(np.r_[np.zeros(8), np.full(9, 0.1), np.full(12, 10 / (100 * np.sqrt(2)))])
    np.testing.assert_allclose(slopes, expected)


def test_write_map_set_rejects_a_no_go_query(lake_map, tmp_path):
    with pytest.raises(QueryError, match=r"map 'lake': goal \(15, 14\) is a no-go cell"):
        write_map_set(tmp_path / "wet", [lake_map], [Query("lake", "q0", (15, 1), (15, 14))])
    root = write_map_set(tmp_path / "dry", [lake_map], [Query("lake", "q0", (15, 1), (15, 28))])
    assert load_map_set(root).load("lake").nogo_mask.sum() == 19 * 6


def test_picture_command_writes_a_small_png(tiny, tmp_path, capsys):
    out = tmp_path / "pics" / "a.png"
    assert main(["picture", str(tiny), "a", str(out), "--query", "q2"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size < 300_000
    assert main(["picture", str(tiny), "a", str(out), "--query", "zz"]) == 2
    assert "map 'a' has no query 'zz'" in capsys.readouterr().err


def test_a_picture_of_a_large_map_is_shaded_from_every_kth_cell():
    from terrain.maps import TerrainMap
    from terrain.mapsets.pictures import PICTURE_MAX_SIDE, _thinned

    small = TerrainMap(np.zeros((PICTURE_MAX_SIDE, 20)), 50.0, name="small")
    assert _thinned(small) is small
    nogo = np.zeros((2 * PICTURE_MAX_SIDE + 1, 30), dtype=bool)
    nogo[3, 6] = True
    big = TerrainMap(np.arange(nogo.size, dtype=float).reshape(nogo.shape), 50.0, name="big", nogo=nogo)
    thin = _thinned(big)  # k = 3: the least stride that brings 4001 cells to at most 2000
    assert thin.shape == (1334, 10) and thin.cell_size == 150.0
    assert thin.elevation[1, 2] == big.elevation[3, 6] and thin.nogo_mask[1, 2] and thin.nogo_mask.sum() == 1
