"""Tests of LOPA's dual-channel dueling Q-network."""

import pytest
import torch
from torch import nn

from lopa.model.network import DualChannelQNetwork, global_features, local_features


def paper_order_reference(net: DualChannelQNetwork) -> nn.ModuleDict:
    """The network exactly as the paper orders it (ReLU before the pool, default memory format),
    sharing ``net``'s weights, to check that the faster implementation computes the same function."""
    gc, lc = net.global_channel, net.local_channel
    return nn.ModuleDict(
        {
            "global": nn.Sequential(
                gc[0], nn.ReLU(), nn.MaxPool2d(2, stride=3), gc[3], nn.ReLU(), nn.Flatten()
            ),
            "local": nn.Sequential(lc[0], nn.ReLU(), lc[2], nn.ReLU(), nn.Flatten()),
            "adv": net.advantage,
            "val": net.value,
        }
    )


def test_feature_sizes_match_the_paper_layers() -> None:
    # global 100 -> conv 98 -> pool(2, stride 3) 33 -> conv 31; local 20 -> 18 -> 16
    assert global_features(100) == 16 * 31 * 31 == 15376
    assert local_features(20) == 10 * 16 * 16 == 2560
    net = DualChannelQNetwork()
    assert net.features == 17936
    g, loc = torch.zeros(2, 3, 100, 100), torch.zeros(2, 1, 20, 20)
    assert net.global_channel[:3](g).shape == (2, 8, 33, 33)
    assert net.global_channel(g).shape == (2, 15376)
    assert net.local_channel[:2](loc).shape == (2, 4, 18, 18)
    assert net.local_channel(loc).shape == (2, 2560)
    assert net(g, loc).shape == (2, 8)


def test_parameter_count_by_hand() -> None:
    convs = (8 * 3 * 3 * 3 + 8) + (16 * 3 * 3 * 8 + 16) + (4 * 3 * 3 * 1 + 4) + (10 * 3 * 3 * 4 + 10)
    advantage = (17936 * 128 + 128) + (128 * 8 + 8)
    value = (17936 * 128 + 128) + (128 * 1 + 1)
    trainable = sum(p.numel() for p in DualChannelQNetwork().parameters() if p.requires_grad)
    assert trainable == convs + advantage + value == 4_594_835


def test_q_is_value_plus_centred_advantage() -> None:
    torch.manual_seed(0)
    net = DualChannelQNetwork(global_size=30, local_size=8, n_actions=5)
    g, loc = torch.randn(4, 3, 30, 30), torch.randn(4, 1, 8, 8)
    q = net(g, loc)
    x = torch.cat([net.global_channel(g), net.local_channel(loc)], dim=1)
    adv, val = net.advantage(x), net.value(x)
    torch.testing.assert_close(q, val + adv - adv.mean(dim=1, keepdim=True))
    # the mean of Q over actions is V, so the advantage stream is identifiable
    torch.testing.assert_close(q.mean(dim=1, keepdim=True), val)


def test_fast_implementation_equals_paper_layer_order() -> None:
    torch.manual_seed(1)
    net = DualChannelQNetwork()
    ref = paper_order_reference(net)
    g = torch.randn(3, 3, 100, 100, requires_grad=True)
    loc = torch.randn(3, 1, 20, 20)
    x = torch.cat([ref["global"](g), ref["local"](loc)], dim=1)
    adv = ref["adv"](x)
    expected = ref["val"](x) + adv - adv.mean(dim=1, keepdim=True)
    (grad_ref,) = torch.autograd.grad(expected.sum(), g)
    q = net(g, loc)
    (grad_net,) = torch.autograd.grad(q.sum(), g)
    torch.testing.assert_close(q, expected)
    torch.testing.assert_close(grad_net, grad_ref)


def test_state_dict_round_trips_into_a_fresh_network() -> None:
    torch.manual_seed(2)
    a, b = DualChannelQNetwork(40, 10), DualChannelQNetwork(40, 10)
    b.load_state_dict(a.state_dict())
    g, loc = torch.randn(2, 3, 40, 40), torch.randn(2, 1, 10, 10)
    torch.testing.assert_close(a(g, loc), b(g, loc))


def test_training_step_reduces_loss() -> None:
    torch.manual_seed(3)
    net = DualChannelQNetwork(global_size=30, local_size=8)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    g, loc, target = torch.randn(16, 3, 30, 30), torch.randn(16, 1, 8, 8), torch.randn(16, 8)
    losses = []
    for _ in range(30):
        opt.zero_grad()
        loss = ((net(g, loc) - target) ** 2).mean()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0]


def test_wrong_shapes_are_rejected() -> None:
    net = DualChannelQNetwork()
    with pytest.raises(ValueError, match="expects views"):
        net(torch.zeros(1, 3, 50, 50), torch.zeros(1, 1, 20, 20))
    with pytest.raises(ValueError, match="too small"):
        DualChannelQNetwork(global_size=8, local_size=20)
