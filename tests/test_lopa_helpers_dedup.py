"""lopa.train.replay.RingCursor: the slot arithmetic both replay buffers share."""

from __future__ import annotations

import numpy as np

from lopa.train.clone import DemoBuffer
from lopa.train.demonstrations import Demos
from lopa.train.replay import RingCursor


def test_claims_wrap_round_and_the_count_stops_at_the_capacity() -> None:
    ring = RingCursor(5)
    assert (ring.claim(3), ring.next, ring.count) == (0, 3, 3)
    assert (ring.claim(4), ring.next, ring.count) == (3, 2, 5)
    assert (ring.claim(), ring.next, ring.count) == (2, 3, 5)
    ring.restore(4, 9)
    assert (ring.next, ring.count) == (4, 4)


def _demos(first: int, n: int) -> Demos:
    states = np.arange(first, first + n)[:, None].repeat(5, axis=1)
    return Demos(states, np.zeros((n, 8), np.float32), np.ones((n, 8), bool), np.zeros((n, 8), np.float32))


def test_a_demo_buffer_overwrites_its_oldest_rows_and_its_checkpoint_restores_the_ring() -> None:
    buffer = DemoBuffer(4)
    buffer.add(_demos(0, 3))
    buffer.add(_demos(3, 3))  # rows 3, 4, 5 go to slots 3, 0, 1
    assert len(buffer) == 4
    assert buffer.data.states[:, 0].tolist() == [4, 5, 2, 3]
    state = buffer.state_dict()
    assert set(state) == {"states", "targets", "passable", "regret", "next"} and state["next"] == 2
    again = DemoBuffer(4)
    again.load_state_dict(state)
    again.add(_demos(6, 1))
    assert len(again) == 4 and again.data.states[:, 0].tolist() == [4, 5, 6, 3]
