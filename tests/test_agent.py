"""LOPA's agent and hybrid exploration: Double-DQN targets, a learning update, annealing, heuristics."""

import dataclasses

import numpy as np
import pytest
import torch
from torch import nn

from lopa.model.spec import AgentSpec, LopaEncoder, MapTable, compact_states
from lopa.train import exploration
from lopa.train.config import PRESETS, ConfigError, TrainConfig
from lopa.train.dqn_agent import DQNAgent, double_dqn_targets
from lopa.train.exploration import HEURISTIC, NETWORK, RANDOM, ExplorationProbs, hybrid_actions
from lopa.train.replay import ReplaySample
from terrain.cost import PaperCost
from terrain.graph import best_moves, cost_to_go
from terrain.maps import TerrainMap

GRID = 5


class OneHotEncoder:
    """A tiny test encoder: one-hot agent and target cells of a GRID x GRID map."""

    def __call__(self, table: MapTable, states: np.ndarray) -> tuple[torch.Tensor, ...]:
        states = np.asarray(states).reshape(-1, 5)
        x = np.zeros((len(states), 2 * GRID * GRID), dtype=np.float32)
        x[np.arange(len(states)), states[:, 1] * GRID + states[:, 2]] = 1
        x[np.arange(len(states)), GRID * GRID + states[:, 3] * GRID + states[:, 4]] = 1
        return (torch.from_numpy(x),)


def tiny_spec() -> AgentSpec:
    return AgentSpec(
        name="tiny",
        encoder=OneHotEncoder(),
        network_class=lambda: nn.Sequential(nn.Linear(2 * GRID * GRID, 32), nn.ReLU(), nn.Linear(32, 8)),
    )


def flat_map(rows: int = GRID, cols: int = GRID) -> TerrainMap:
    return TerrainMap(np.zeros((rows, cols)), 100.0, name="flat")


def test_double_dqn_target_hand_case():
    q_online = torch.tensor([[1.0, 5.0, 2.0], [3.0, 0.0, 1.0]])
    q_target = torch.tensor([[10.0, 20.0, 30.0], [7.0, 8.0, 9.0]])
    targets = double_dqn_targets(q_online, q_target, torch.tensor([1.0, -1.0]), torch.tensor([0.0, 1.0]), 0.5)
    # row 0: online picks action 1, target values it 20 -> 1 + 0.5 * 20 (not max 30: that is plain DQN)
    # row 1: terminated -> the reward alone
    assert targets.tolist() == [11.0, -1.0]


def sample(states, actions, rewards, next_states, terminated) -> ReplaySample:
    n = len(states)
    return ReplaySample(
        states, np.asarray(actions), np.asarray(rewards, np.float32), next_states, np.asarray(terminated),
        np.ones(n, np.float32), np.arange(n),
    )  # fmt: skip


def test_update_reduces_td_loss_on_a_fixed_batch():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    config = dataclasses.replace(TrainConfig(), learning_rate=1e-2, target_update_interval=10_000)
    agent = DQNAgent(tiny_spec(), config)
    table = MapTable.from_maps([flat_map()])
    n = 64
    states = compact_states(np.zeros(n), rng.integers(0, GRID, (n, 2)), rng.integers(0, GRID, (n, 2)))
    next_states = compact_states(np.zeros(n), rng.integers(0, GRID, (n, 2)), states[:, 3:5])
    batch = sample(states, rng.integers(0, 8, n), rng.normal(size=n), next_states, rng.random(n) < 0.3)
    first = agent.update(table, batch)
    for _ in range(200):
        last = agent.update(table, batch)
    assert last.loss < 0.2 * first.loss
    assert last.td_errors.shape == (n,) and agent.updates == 201


def test_target_network_hard_update_every_interval():
    config = dataclasses.replace(TrainConfig(), learning_rate=1e-2, target_update_interval=3)
    agent = DQNAgent(tiny_spec(), config)
    table = MapTable.from_maps([flat_map()])
    s = compact_states(np.zeros(4), np.ones((4, 2)), np.zeros((4, 2)))
    batch = sample(s, np.arange(4), np.ones(4), s, np.zeros(4, bool))
    frozen = [p.clone() for p in agent.target.parameters()]
    agent.update(table, batch)
    agent.update(table, batch)
    assert all(torch.equal(a, b) for a, b in zip(agent.target.parameters(), frozen, strict=True))
    agent.update(table, batch)
    assert all(
        torch.equal(a, b) for a, b in zip(agent.target.parameters(), agent.online.parameters(), strict=True)
    )


def test_lopa_encoder_gives_the_networks_views():
    table = MapTable.from_maps([flat_map(30, 30)])
    g, loc = LopaEncoder()(table, compact_states(np.zeros(2), [[1, 2], [3, 4]], [[20, 20], [5, 5]]))
    assert g.shape == (2, 3, 100, 100) and loc.shape == (2, 1, 20, 20) and g.dtype == torch.float32


def test_exploration_anneals_linearly_then_holds():
    config = PRESETS["paper"]
    start = exploration.exploration_probs(config, 0)
    assert (start.random, start.heuristic, start.network) == (0.4, 0.4, 0.2)
    end_episode = int(config.anneal_fraction * config.episodes)
    mid = exploration.exploration_probs(config, end_episode // 2)
    assert mid.network == pytest.approx((0.2 + 0.99) / 2)
    for episode in (end_episode, config.episodes - 1):
        end = exploration.exploration_probs(config, episode)
        assert end.network == pytest.approx(0.99)
        assert end.random + end.heuristic == pytest.approx(0.01)


def test_config_rejects_probabilities_that_do_not_sum_to_one():
    with pytest.raises(ConfigError, match="sum to 1"):
        TrainConfig(p_network_end=0.5)
    with pytest.raises(ConfigError, match="unknown config field"):
        TrainConfig().with_overrides({"nope": "1"})
    assert TrainConfig().with_overrides({"episodes": "7", "heuristic": "expert"}).episodes == 7


def test_greedy_heuristic_moves_toward_target_and_breaks_ties_by_cost():
    z = np.zeros((3, 3))
    z[1, 1] = 1000.0  # a pillar: the straight move S from (0, 1) is impassable
    z[1, 0] = 5.0  # SW climbs, SE does not: equal distance, SE is cheaper
    terrain = TerrainMap(z, 100.0)
    edges = PaperCost().edge_costs(terrain)
    agent, target = (0, 1), (2, 1)
    assert not edges.passable[4, 0, 1]
    assert exploration.greedy_action(edges.passable[:, 0, 1], edges.cost[:, 0, 1], agent, target) == 3  # SE
    flat = PaperCost().edge_costs(flat_map())
    assert exploration.greedy_action(flat.passable[:, 2, 2], flat.cost[:, 2, 2], (2, 2), (0, 4)) == 1  # NE
    assert exploration.greedy_action(np.zeros(8, bool), flat.cost[:, 2, 2], (2, 2), (0, 4)) == -1


def test_expert_heuristic_is_the_optimal_next_move():
    z = np.zeros((5, 5))
    z[1:4, 2] = 1000.0  # a wall in the middle column: the optimum goes round it
    terrain = TerrainMap(z, 100.0)
    best = best_moves(terrain, cost_to_go(terrain, (2, 4)))
    action = exploration.expert_action(best, (2, 0))
    assert action in (1, 3)  # NE or SE, round the wall; greedy would try E into it
    assert exploration.expert_action(best, (2, 4)) == -1


def test_hybrid_actions_use_each_source():
    rng = np.random.default_rng(0)
    passable = np.zeros((50, 8), bool)
    passable[:, [2, 5]] = True
    heuristic = np.full(50, 2)
    calls = []

    def network(idx):
        calls.append(idx)
        return np.full(len(idx), 7)

    actions, sources = hybrid_actions(ExplorationProbs(1, 0, 0), rng, passable, heuristic, network)
    assert set(actions) <= {2, 5} and (sources == RANDOM).all() and not calls
    actions, sources = hybrid_actions(ExplorationProbs(0, 1, 0), rng, passable, heuristic, network)
    assert (actions == 2).all() and (sources == HEURISTIC).all()
    actions, sources = hybrid_actions(ExplorationProbs(0, 0, 1), rng, passable, heuristic, network)
    assert (actions == 7).all() and (sources == NETWORK).all() and len(calls) == 1 and len(calls[0]) == 50
    _, sources = hybrid_actions(ExplorationProbs(0.3, 0.3, 0.4), rng, passable, heuristic, network)
    assert {RANDOM, HEURISTIC, NETWORK} == set(sources)
