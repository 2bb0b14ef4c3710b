"""DQfD-style fine-tuning: the margin and TD losses, the transitions they price, and a tiny run."""

import dataclasses
import json

import numpy as np
import pytest
import torch
from conftest import TINY_CLONE as TINY

from lopa.planner.learned import LopaPlanner
from lopa.train.clone import CloneConfig, CloneError, CloneTrainer
from lopa.train.dqfd import Transitions, expert_actions, margin_loss, td_loss, transitions
from terrain.cost import PaperCost
from terrain.moves import MOVE_ARRAY

INF = float("inf")


def test_the_margin_loss_is_zero_once_the_expert_leads_every_move_by_its_capped_regret():
    regret = torch.tensor([[0.0, 0.2, 3.0, INF, 0.5, 0.5, 0.5, 0.5]])
    passable = torch.isfinite(regret)
    ranked = torch.tensor([[0.0, -0.2, -1.0, 50.0, -0.5, -0.5, -0.5, -0.5]])  # the impassable move is ignored
    assert margin_loss(ranked, regret, passable, cap=1.0).item() == pytest.approx(0.0)
    too_close = ranked.clone()
    too_close[0, 1] = -0.05  # the second-best move is 0.15 too close
    assert margin_loss(too_close, regret, passable, cap=1.0).item() == pytest.approx(0.15)
    both = margin_loss(torch.cat([ranked, too_close]), regret.repeat(2, 1), passable.repeat(2, 1), cap=1.0)
    assert both.item() == pytest.approx(0.075)  # the mean over the batch
    q = torch.zeros(1, 8, requires_grad=True)
    margin_loss(q, regret, passable, cap=1.0).backward()
    assert q.grad[0, 0] < 0 < q.grad[0, 2] and q.grad[0, 3] == 0  # raise the expert, lower the worst


def test_transitions_price_each_move_and_mark_the_goal(small_map):
    edges = PaperCost().edge_costs(small_map)
    states = np.array([[0, 10, 10, 10, 11], [1, 10, 10, 20, 20]])  # map 1: the same map, another unit
    east = move((0, 1))
    moves = transitions(states, np.array([east, east]), [edges, edges], [2.0, 4.0])
    assert moves.next_states[:, 1:3].tolist() == [[10, 11], [10, 11]]
    assert moves.terminal.tolist() == [True, False]
    assert moves.rewards.tolist() == pytest.approx([-edges.cost[east, 10, 10] / u for u in (2.0, 4.0)])
    assert moves.next_passable[1].tolist() == edges.passable[:, 10, 11].tolist()
    last = small_map.elevation.shape[0] - 1
    for cell, step in (((0, 5), (-1, 0)), ((last, 5), (1, 0)), ((5, last), (0, 1))):  # off every edge
        with pytest.raises(ValueError, match="impassable"):
            transitions(np.array([[0, *cell, 20, 20]]), np.array([move(step)]), [edges], [2.0])


def move(step):
    return next(a for a, (dr, dc) in enumerate(MOVE_ARRAY) if (dr, dc) == step)


def test_the_td_target_bootstraps_from_the_best_passable_next_move_and_stops_at_the_goal():
    batch = Transitions(
        actions=np.array([0, 1, 2]),
        rewards=np.array([-1.0, -2.0, -1.0], np.float32),
        next_states=np.zeros((3, 5), np.int64),
        terminal=np.array([False, True, False]),
        next_passable=np.array([[True, True] + [False] * 6, [True] * 8, [False] * 8]),
    )
    next_q = torch.tensor([[-3.0, -4.0, 99.0, 0, 0, 0, 0, 0], [5.0] * 8, [7.0] * 8])
    q = torch.zeros(3, 8)
    q[0, 0], q[1, 1] = -4.0, -2.0  # -1 + max(-3, -4): exact; the goal's target is its reward alone
    q[2, 2] = 123.0  # a dead end that is not the goal has no target: left out
    assert td_loss(q, batch, next_q, gamma=1.0).item() == pytest.approx(0.0)
    q[0, 0] = -3.5
    assert td_loss(q, batch, next_q, gamma=1.0).item() == pytest.approx(0.5 * 0.5**2 / 2)
    q[0, 0] = -2.5  # the discount applies to the bootstrap: -1 + 0.5 * -3
    assert td_loss(q, batch, next_q, gamma=0.5).item() == pytest.approx(0.0)
    q[0, 0] = 0.0  # an error of 4 is in Huber's linear part: 4 - 0.5
    assert td_loss(q, batch, next_q, gamma=1.0).item() == pytest.approx((4.0 - 0.5) / 2)
    dead = dataclasses.replace(batch, terminal=np.zeros(3, bool), next_passable=np.zeros((3, 8), bool))
    assert td_loss(q, dead, next_q, gamma=1.0).item() == 0.0  # no target at all: zero, not NaN
    assert expert_actions(np.array([[0.3, 0.0, 0.0, INF]])).tolist() == [1]


@pytest.mark.parametrize("td_weight", [0.0, 1.0])
def test_a_tiny_dqfd_run_fine_tunes_resumes_and_loads_as_lopa(
    clone_sets, tiny_clone_run, tmp_path, td_weight
):
    train, val = clone_sets
    base = tiny_clone_run
    config = dataclasses.replace(
        TINY,
        loss="dqfd",
        td_weight=td_weight,
        target_sync_steps=3,
        init_weights=str(base / "lopa.safetensors"),
    )
    out = tmp_path / "dqfd"
    trainer = CloneTrainer(dataclasses.replace(config, max_steps=4), train, val, out, seed=1)
    assert (trainer.target_network is not None) == (td_weight > 0)
    trainer.run()
    before = dict(trainer.network.state_dict())
    resumed = CloneTrainer(config, train, val, out, seed=1)
    assert resumed.run(resume=True).step == TINY.max_steps
    assert any(not torch.equal(before[k], v) for k, v in resumed.network.state_dict().items())
    if td_weight > 0:  # the target network travels with the checkpoint
        assert "target_network" in torch.load(out / "checkpoint.pt", weights_only=True)
    sidecar = json.loads((out / "lopa.json").read_text())
    assert sidecar["method"].startswith("DQfD-style") and ("TD" in sidecar["method"]) == (td_weight > 0)
    assert sidecar["config"]["loss"] == "dqfd"
    LopaPlanner(weights=str(out / "lopa.safetensors"))  # the network is LOPA's, unchanged


def test_the_trainer_steps_on_the_dqfd_loss_and_syncs_its_target_network(clone_sets, tmp_path):
    train, val = clone_sets
    config = dataclasses.replace(TINY, loss="dqfd", q_scale=0.5, max_steps=1, target_sync_steps=1)
    trainer = CloneTrainer(config, train, val, tmp_path / "run", seed=1)
    while len(trainer.buffer) < 64:
        trainer.buffer.add(trainer.sampler.sample(trainer.rng))
    batch = trainer.buffer.sample(16, trainer.rng)
    encoder = trainer.spec.encoder
    with torch.no_grad():
        q = trainer.network(*encoder(trainer.table, batch.states)) * 0.5
        passable = torch.as_tensor(batch.passable)
        greedy = q.masked_fill(~passable, -torch.inf).argmax(dim=1).numpy()
        states = np.concatenate([batch.states, batch.states])
        moves = transitions(states, np.concatenate([expert_actions(batch.regret), greedy]), trainer.edges,
                            trainer.sampler.units)  # fmt: skip
        next_q = trainer.target_network(*encoder(trainer.table, moves.next_states)) * 0.5
        expected = margin_loss(q, torch.as_tensor(batch.regret), passable, config.margin_cap) + td_loss(
            torch.cat([q, q]), moves, next_q, config.gamma
        )
    assert trainer.update(batch, 1e-4)[0] == pytest.approx(expected.item(), rel=1e-4)
    with torch.no_grad():  # the target network copies the online one at step 0
        for parameter in trainer.network.parameters():
            parameter.add_(0.01)
    online = {k: v.clone() for k, v in trainer.network.state_dict().items()}
    trainer.run()
    assert all(torch.equal(v, online[k]) for k, v in trainer.target_network.state_dict().items())
    saved = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=True)["target_network"]
    resumed = CloneTrainer(dataclasses.replace(config, max_steps=2), train, val, tmp_path / "run", seed=1)
    resumed.load()
    assert all(torch.equal(v, saved[k]) for k, v in resumed.target_network.state_dict().items())


def test_an_unknown_loss_is_a_one_line_error(clone_sets, tmp_path):
    train, val = clone_sets
    with pytest.raises(CloneError, match="loss: 'hinge' is not one of cross_entropy, dqfd"):
        CloneTrainer(CloneConfig(loss="hinge"), train, val, tmp_path)
