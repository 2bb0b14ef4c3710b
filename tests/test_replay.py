"""The sum tree, the proportional prioritized replay buffer, and the ring of slots both replay
buffers share (:class:`lopa.train.replay.RingCursor`, the cloning trainer's ``DemoBuffer`` too)."""

import numpy as np
import pytest

from lopa.train.clone import DemoBuffer
from lopa.train.demonstrations import Demos
from lopa.train.replay import PrioritizedReplayBuffer, RingCursor, SumTree, TargetMixReplay


def filled_buffer(n: int, capacity: int | None = None, state_dim: int = 5) -> PrioritizedReplayBuffer:
    buf = PrioritizedReplayBuffer(capacity or n, state_dim)
    for i in range(n):
        s = np.full(state_dim, i, dtype=np.int32)
        buf.add(s, i % 8, float(i), s + 1, i % 3 == 0)
    return buf


@pytest.mark.parametrize("capacity", [1, 2, 7, 8, 100, 1000])
def test_sum_tree_total_and_find_match_brute_force(capacity: int) -> None:
    rng = np.random.default_rng(capacity)
    tree = SumTree(capacity)
    values = rng.uniform(0, 5, capacity) * (rng.random(capacity) > 0.3)  # some zero leaves
    values[0] = 1.0
    tree.update(np.arange(capacity), values)
    assert tree.total == pytest.approx(values.sum())
    cum = np.cumsum(values)
    prefix = rng.uniform(0, values.sum(), 2000)
    expected = np.searchsorted(cum, prefix, side="right")
    np.testing.assert_array_equal(tree.find(prefix), expected)
    assert (values[tree.find(prefix)] > 0).all()


def test_sum_tree_incremental_updates_keep_exact_sums() -> None:
    rng = np.random.default_rng(0)
    tree = SumTree(37)
    values = np.zeros(37)
    for _ in range(500):
        idx = rng.integers(0, 37, size=4)
        vals = rng.uniform(0, 10, size=4)
        tree.update(idx, vals)
        for i, v in zip(idx, vals, strict=True):
            values[i] = v
        one = int(rng.integers(0, 37))  # the scalar fast path
        values[one] = rng.uniform(0, 10)
        tree.update(one, values[one])
    np.testing.assert_allclose(tree.leaves, values)
    assert tree.total == pytest.approx(values.sum(), rel=1e-12)
    assert tree.find(values.sum() * 2)[0] == np.flatnonzero(values)[-1]  # beyond total: last non-zero


def test_sum_tree_rejects_bad_values() -> None:
    tree = SumTree(4)
    with pytest.raises(ValueError):
        tree.update(0, -1.0)
    with pytest.raises(IndexError):
        tree.update(4, 1.0)
    with pytest.raises(ValueError):
        SumTree(0)


def test_sampling_frequencies_follow_priorities() -> None:
    n, alpha = 10, 0.6
    buf = PrioritizedReplayBuffer(n, 2, alpha=alpha)
    for i in range(n):
        buf.add(np.array([i, i]), 0, 0.0, np.array([i, i]), False)
    td = np.arange(1, n + 1, dtype=float) ** 2
    buf.update_priorities(np.arange(n), td)
    expected_p = (td + buf.eps) ** alpha / ((td + buf.eps) ** alpha).sum()
    rng = np.random.default_rng(42)
    draws = 400
    counts = np.zeros(n)
    for _ in range(draws):
        sample = buf.sample(64, beta=0.5, rng=rng)
        np.testing.assert_array_equal(sample.states[:, 0], sample.indices)
        counts += np.bincount(sample.indices, minlength=n)
    total = draws * 64
    chi2 = (((counts - total * expected_p) ** 2) / (total * expected_p)).sum()
    assert chi2 < 27.9  # chi-square 99.9% quantile with 9 degrees of freedom
    np.testing.assert_allclose(counts / total, expected_p, atol=0.01)


def test_importance_weights_formula() -> None:
    buf = filled_buffer(6)
    td = np.array([0.1, 0.5, 1.0, 2.0, 3.0, 4.0])
    buf.update_priorities(np.arange(6), td)
    beta = 0.7
    sample = buf.sample(32, beta=beta, rng=np.random.default_rng(1))
    p = (td + buf.eps) ** buf.alpha
    probs = p / p.sum()
    w_all = (6 * probs) ** -beta
    expected = w_all[sample.indices] / w_all.max()
    np.testing.assert_allclose(sample.weights, expected, rtol=1e-5)
    assert sample.weights.dtype == np.float32 and sample.weights.max() <= 1.0
    assert sample.indices.dtype == np.int64 and sample.actions.dtype == np.int64
    assert sample.states.dtype == np.int32 and sample.rewards.dtype == np.float32
    assert sample.terminated.dtype == bool


def test_stratified_sampling_covers_every_segment() -> None:
    buf = filled_buffer(16)  # all priorities equal: segment k holds exactly slot k
    sample = buf.sample(16, beta=0.4, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(sample.indices, np.arange(16))
    np.testing.assert_array_equal(sample.weights, np.ones(16, dtype=np.float32))


def test_wraparound_overwrites_oldest() -> None:
    buf = filled_buffer(13, capacity=5)
    assert len(buf) == 5
    # slots hold transitions 10, 11, 12, 8, 9 (13 adds into 5 slots)
    np.testing.assert_array_equal(buf.states[:, 0], [10, 11, 12, 8, 9])
    np.testing.assert_array_equal(buf.next_states[:, 0], [11, 12, 13, 9, 10])
    np.testing.assert_array_equal(buf.rewards, [10, 11, 12, 8, 9])
    np.testing.assert_array_equal(buf.terminated, [False, False, True, False, True])
    sample = buf.sample(200, beta=1.0, rng=np.random.default_rng(0))
    assert set(sample.states[:, 0]) <= {8, 9, 10, 11, 12}


def test_new_transitions_get_max_priority_and_updates_shift_sampling() -> None:
    buf = filled_buffer(4, capacity=8)
    np.testing.assert_allclose(buf.priorities, 1.0)
    buf.update_priorities(np.array([0, 1, 2, 3]), np.array([1.0, 1.0, 1.0, 31.0]))
    high = (31.0 + buf.eps) ** 0.6
    assert buf.priorities[3] == pytest.approx(high, rel=1e-9)
    buf.add(np.zeros(5), 0, 0.0, np.zeros(5), False)
    assert buf.priorities[4] == pytest.approx(high, rel=1e-9)
    sample = buf.sample(1000, beta=0.4, rng=np.random.default_rng(5))
    share_high = np.isin(sample.indices, [3, 4]).mean()
    low = (1.0 + buf.eps) ** 0.6
    expected = 2 * high / (2 * high + 3 * low)
    assert share_high == pytest.approx(expected, abs=0.01)


def test_bad_input_is_rejected() -> None:
    buf = PrioritizedReplayBuffer(4, 3)
    with pytest.raises(ValueError, match="empty"):
        buf.sample(2, 0.4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="shape"):
        buf.add(np.zeros(2), 0, 0.0, np.zeros(3), False)
    buf.add(np.zeros(3), 0, 0.0, np.zeros(3), False)
    with pytest.raises(IndexError):
        buf.update_priorities(np.array([1]), np.array([1.0]))
    with pytest.raises(ValueError, match="finite"):
        buf.update_priorities(np.array([0]), np.array([np.nan]))


def test_state_dict_round_trip_through_a_weights_only_checkpoint(tmp_path) -> None:
    import torch

    buf = filled_buffer(13, capacity=5)
    buf.update_priorities(np.array([0, 3]), np.array([4.0, 0.5]))
    torch.save(buf.state_dict(), tmp_path / "replay.pt")
    restored = PrioritizedReplayBuffer(5, 5)
    restored.load_state_dict(torch.load(tmp_path / "replay.pt", weights_only=True))
    assert len(restored) == len(buf)
    for name in ("states", "next_states", "actions", "rewards", "terminated", "priorities"):
        np.testing.assert_array_equal(getattr(restored, name), getattr(buf, name))
    a = buf.sample(64, 0.5, np.random.default_rng(3))
    b = restored.sample(64, 0.5, np.random.default_rng(3))
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_array_equal(a.weights, b.weights)
    restored.add(np.zeros(5), 0, 0.0, np.zeros(5), False)  # continues the ring where buf would
    buf.add(np.zeros(5), 0, 0.0, np.zeros(5), False)
    np.testing.assert_array_equal(restored.states, buf.states)
    with pytest.raises(ValueError, match="does not fit"):
        PrioritizedReplayBuffer(3, 5).load_state_dict(buf.state_dict())


def test_target_mix_replay_mixes_batches_and_writes_priorities_back_to_each_buffer() -> None:
    replay = TargetMixReplay(capacity=20, target_capacity=5, state_dim=2)
    for i in range(12):
        replay.add(np.array([i, i]), 0, 0.0, np.array([i, i]), terminated=i % 4 == 3)  # 3 reach the target
    assert len(replay) == 12 and len(replay.target) == 3
    rng = np.random.default_rng(0)
    batch = replay.sample(8, n_target=4, beta=0.5, rng=rng)  # only 3 target transitions exist
    from_target = batch.indices >= replay.main.capacity
    assert len(batch.indices) == 8 and from_target.sum() == 3
    assert (batch.terminated[from_target]).all() and set(batch.states[from_target, 0]) <= {3, 7, 11}
    replay.update_priorities(batch, np.full(8, 2.0))
    expected = (2.0 + replay.main.eps) ** replay.main.alpha
    np.testing.assert_allclose(replay.main.priorities[batch.indices[~from_target]], expected)
    np.testing.assert_allclose(replay.target.priorities[batch.indices[from_target] - 20], expected)
    state = replay.state_dict()
    again = TargetMixReplay(capacity=20, target_capacity=5, state_dim=2)
    again.load_state_dict(state)
    np.testing.assert_array_equal(again.target.priorities, replay.target.priorities)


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
