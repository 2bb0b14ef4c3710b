"""The one atomic writer (:mod:`terrain.files`): a reader sees the old file or the new one, never half."""

from __future__ import annotations

import os
import threading

import pytest

from terrain.files import atomic_write, atomic_write_bytes, atomic_write_text


def test_atomic_write_keeps_the_old_file_when_interrupted(tmp_path, monkeypatch):
    target = tmp_path / "t.csv"
    atomic_write_text(target, "old\n")

    def boom(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr("terrain.files.os.replace", boom)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "new\n")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]  # the temporary file is gone


def test_a_failing_writer_leaves_neither_a_file_nor_a_temporary_one(tmp_path):
    def half(tmp):
        tmp.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(tmp_path / "sub" / "w.bin", half)
    assert list((tmp_path / "sub").iterdir()) == []


def test_two_writers_of_one_file_never_share_a_temporary_file(tmp_path):
    target, seen, both = tmp_path / "shared.txt", [], threading.Barrier(2)

    def writer(text):
        def write(tmp):
            seen.append(tmp.name)
            both.wait(timeout=10)  # both temporary files exist at once
            tmp.write_text(text)

        atomic_write(target, write)

    threads = [threading.Thread(target=writer, args=(t,)) for t in ("a", "b")]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(set(seen)) == 2 and all(name.startswith(".shared.txt.") for name in seen)
    assert target.read_text() in ("a", "b") and [p.name for p in tmp_path.iterdir()] == ["shared.txt"]


def test_the_file_gets_the_umasks_permissions_not_a_temporary_files(tmp_path):
    mask = os.umask(0)
    os.umask(mask)
    path = atomic_write_bytes(tmp_path / "w.bin", b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # mkstemp's 0600 would hide it from others
