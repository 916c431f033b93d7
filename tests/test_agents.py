"""Learners: losses against hand-computed values, masking, networks, replay buffers, graph batching."""

from __future__ import annotations

import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torch_geometric")

from torch import nn

from drystone.agents import (
    A2C,
    QCNN,
    SAC,
    GraphCodec,
    GraphReplayBuffer,
    GridCodec,
    GridObservation,
    GridReplayBuffer,
    LearnerConfig,
    MaskedCategorical,
    NetworkConfig,
    Observations,
    PolicyCNN,
    build_learner,
    epsilon_greedy,
    grid_channel_scale,
    soft_update,
)
from drystone.agents.a2c import a2c_losses, a2c_target
from drystone.agents.networks import CNNTrunk, GraphNet
from drystone.agents.replay import TransitionBatch
from drystone.agents.sac import sac_actor_loss, sac_alpha_loss, sac_critic_loss, sac_target
from drystone.envs import AssemblyEnv, make_config

LN2, LN3 = math.log(2.0), math.log(3.0)


def t(x, dtype=torch.float32):
    return torch.tensor(x, dtype=dtype)


# ------------------------------------------------------------------ the 2-action batch of the hand tests
# state 0: both actions legal, logits (0, ln 3) → π = (1/4, 3/4); state 1: only action 0 legal → π = (1, 0)
LOGITS = t([[0.0, LN3], [0.5, 7.0]])
MASK = t([[1, 1], [1, 0]], torch.bool)
Q1, Q2 = t([[1.0, 2.0], [0.5, 9.0]]), t([[1.5, 1.0], [0.7, -3.0]])
ACTION = t([1, 0], torch.long)
REWARD = t([0.2, -2.0])
TERMINAL = t([False, True], torch.bool)
# next states: s′_0 has both actions, uniform π′; s′_1 is terminal (all-zero mask)
NEXT_LOGITS = t([[0.0, 0.0], [3.0, -1.0]])
NEXT_MASK = t([[1, 1], [0, 0]], torch.bool)
NQ1, NQ2 = t([[2.0, 4.0], [50.0, 50.0]]), t([[3.0, 1.0], [50.0, 50.0]])
GAMMA, H_T, LB = 0.9, 1.8, -2.0
# hand values, α = 0.5 (α⁺ = 0.5)
V0 = 0.5 * 3 + 0.5 * 1 + 0.5 * LN2                 # min(V′_1 = 3 + αH, V′_2 = 2 + αH)
Y = [0.2 + GAMMA * V0, -2.0 + GAMMA * 0.5 * H_T]    # terminal: r + γ α⁺ H_t
H0 = -(0.25 * math.log(0.25) + 0.75 * math.log(0.75))


def huber(d):
    return 0.5 * d * d if abs(d) < 1 else abs(d) - 0.5


def test_hand_values_are_what_the_comments_say():
    assert Y == pytest.approx([2.311916, -1.19], abs=1e-6)
    assert H0 == pytest.approx(0.562335, abs=1e-6)


def test_sac_target_and_critic_losses_by_hand():
    alpha_plus = t(0.5)
    tgt = sac_target(REWARD, TERMINAL, MaskedCategorical(NEXT_LOGITS, NEXT_MASK), NQ1, NQ2, alpha_plus,
                     GAMMA, H_T, LB)
    assert tgt.y.tolist() == pytest.approx(Y, abs=1e-6)
    assert tgt.v_next.tolist() == pytest.approx([V0, 0.5 * H_T], abs=1e-6)
    assert tgt.v_next_no_entropy.tolist() == pytest.approx([2.0, 0.0], abs=1e-6)
    l1 = sac_critic_loss(Q1, ACTION, tgt.y, 1.0)
    l2 = sac_critic_loss(Q2, ACTION, tgt.y, 1.0)
    # Q1(s, a) = (2, 0.5), Q2(s, a) = (1, 0.7); Huber δ = 1, batch mean
    assert float(l1) == pytest.approx((huber(2.0 - Y[0]) + huber(0.5 - Y[1])) / 2, abs=1e-6)
    assert float(l2) == pytest.approx((huber(1.0 - Y[0]) + huber(0.7 - Y[1])) / 2, abs=1e-6)
    assert float(l1) == pytest.approx(0.619323, abs=1e-6) and float(l2) == pytest.approx(1.100958, abs=1e-6)


def test_sac_target_lower_bound_clamps_the_next_value():
    low = t([[-9.0, -9.0], [0.0, 0.0]])
    tgt = sac_target(REWARD, TERMINAL, MaskedCategorical(NEXT_LOGITS, NEXT_MASK), low, low, t(0.5), GAMMA, H_T, LB)
    assert float(tgt.v_next[0]) == pytest.approx(LB)           # −9 + 0.5 ln 2 < −2 → −2
    assert float(tgt.y[0]) == pytest.approx(0.2 + GAMMA * LB)
    free = sac_target(REWARD, TERMINAL, MaskedCategorical(NEXT_LOGITS, NEXT_MASK), low, low, t(0.5), GAMMA, H_T, None)
    assert float(free.v_next[0]) == pytest.approx(-9.0 + 0.5 * LN2, abs=1e-6)


def test_sac_actor_and_alpha_losses_by_hand():
    dist = MaskedCategorical(LOGITS, MASK)
    q_min = torch.minimum(Q1, Q2)   # ((1, 1), (0.5, −3)); the illegal −3 has probability 0
    actor = sac_actor_loss(dist, q_min, t(0.5))
    assert float(actor) == pytest.approx(((-0.5 * H0 - 1.0) + (0.0 - 0.5)) / 2, abs=1e-6)
    assert float(actor) == pytest.approx(-0.890584, abs=1e-6)
    mean_h = dist.entropy().mean()
    assert float(mean_h) == pytest.approx(H0 / 2, abs=1e-6)
    # α = 0.5: ELU(α) = α
    assert float(sac_alpha_loss(t(0.5), mean_h, H_T)) == pytest.approx(0.5 * (H0 / 2 - H_T), abs=1e-6)
    # α = −0.5: ELU(α) = e^α − 1 and its gradient e^α (the entropy is below target → α must grow)
    a = torch.tensor(-0.5, requires_grad=True)
    loss = sac_alpha_loss(a, mean_h, H_T)
    loss.backward()
    assert float(loss.detach()) == pytest.approx((math.exp(-0.5) - 1) * (H0 / 2 - H_T), abs=1e-6)
    assert float(a.grad) == pytest.approx(math.exp(-0.5) * (H0 / 2 - H_T), abs=1e-6)
    assert float(a.grad) < 0


class TableNet(nn.Module):
    """A network whose output for observation i is row i of a table (inputs are row ids)."""

    def __init__(self, table, value=False):
        super().__init__()
        self.table = nn.Parameter(table.clone())
        self.value = value

    def forward(self, obs):
        out = self.table[obs.inputs]
        return out[:, 0] if self.value else out


def two_action_batch():
    # rows 0, 1 are s; rows 2, 3 are s′ of the same tables
    obs = Observations(t([0, 1], torch.long), MASK)
    nxt = Observations(t([2, 3], torch.long), NEXT_MASK)
    return TransitionBatch(obs, ACTION, REWARD, nxt, TERMINAL)


def test_sac_update_reports_the_hand_computed_losses():
    cfg = LearnerConfig(gamma=GAMMA, target_entropy=H_T, lower_bound_v=LB, init_alpha=0.5, lr=1e-9,
                        lr_alpha=1e-3, tau=0.5, weight_decay=0.0)
    sac = SAC(TableNet(torch.cat([LOGITS, NEXT_LOGITS])), TableNet(torch.cat([Q1, NQ1])),
              TableNet(torch.cat([Q2, NQ2])), cfg)
    m = sac.update(two_action_batch())
    assert m["target"] == pytest.approx(sum(Y) / 2, abs=1e-5)
    assert m["critic_loss_0"] == pytest.approx(0.619323, abs=1e-5)
    assert m["critic_loss_1"] == pytest.approx(1.100958, abs=1e-5)
    assert m["q_0"] == pytest.approx(1.25) and m["q_1"] == pytest.approx(0.85)
    assert m["actor_loss"] == pytest.approx(-0.890584, abs=1e-5)   # critics barely moved (lr 1e-9)
    assert m["alpha_loss"] == pytest.approx(0.5 * (H0 / 2 - H_T), abs=1e-6)
    assert m["alpha"] == pytest.approx(0.5) and m["policy_entropy"] == pytest.approx(H0 / 2, abs=1e-6)
    assert float(sac.alpha.detach()) > 0.5   # entropy below target: α grew
    # soft update with τ = 0.5 moved the targets halfway to the (unchanged) critics: NQ1 rows were the
    # critics' own rows 2, 3, so the targets still equal them
    assert torch.allclose(sac.targets[0].table, sac.critics[0].table, atol=1e-6)


def test_a2c_losses_by_hand():
    v = t([1.0, 0.5, -1.0])
    next_v = t([2.0, -5.0, 3.0])
    reward = t([0.2, -0.2, -2.0])
    terminal = t([False, False, True], torch.bool)
    y = a2c_target(reward, terminal, next_v, GAMMA, LB)
    assert y.tolist() == pytest.approx([0.2 + 0.9 * 2.0, -0.2 + 0.9 * LB, -2.0], abs=1e-6)  # −5 clamped to −2
    assert a2c_target(reward, terminal, next_v, GAMMA, None)[1] == pytest.approx(-0.2 - 4.5)
    logits = t([[0.0, LN3], [0.5, 7.0], [LN2, 0.0]])
    mask = t([[1, 1], [1, 0], [1, 1]], torch.bool)
    action = t([1, 0, 0], torch.long)
    losses = a2c_losses(v, y, MaskedCategorical(logits, mask), action, log_eps=0.0)
    assert float(losses.value) == pytest.approx((1.0 + 2.5**2 + 1.0) / 3, abs=1e-6)
    assert losses.advantage.tolist() == pytest.approx([1.0, -2.5, -1.0], abs=1e-6)
    # −mean(A · log π(a)): log(3/4), log 1, log(2/3)
    expected = -(1.0 * math.log(0.75) + (-2.5) * 0.0 + (-1.0) * math.log(2 / 3)) / 3
    assert float(losses.policy) == pytest.approx(expected, abs=1e-6)
    assert float(losses.policy) == pytest.approx(-0.039261, abs=1e-6)
    floored = a2c_losses(v, y, MaskedCategorical(logits, mask), action, log_eps=1e-10)
    assert float(floored.policy) == pytest.approx(expected, abs=1e-6)


def test_a2c_update_reports_the_hand_computed_losses():
    cfg = LearnerConfig(gamma=GAMMA, lower_bound_v=LB, lr=1e-9, weight_decay=0.0)
    values = t([[1.0], [0.5], [2.0], [-5.0]])
    a2c = A2C(TableNet(torch.cat([LOGITS, NEXT_LOGITS])), TableNet(values, value=True), cfg)
    batch = two_action_batch()
    batch = TransitionBatch(batch.obs, batch.action, batch.reward, batch.next_obs, t([False, False], torch.bool))
    m = a2c.update(batch)
    y = [0.2 + 0.9 * 2.0, -2.0 + 0.9 * LB]
    assert m["target"] == pytest.approx(sum(y) / 2, abs=1e-5)
    assert m["value_loss"] == pytest.approx(((1.0 - y[0]) ** 2 + (0.5 - y[1]) ** 2) / 2, abs=1e-5)
    adv = [y[0] - 1.0, y[1] - 0.5]
    assert m["actor_loss"] == pytest.approx(-(adv[0] * math.log(0.75) + adv[1] * 0.0) / 2, abs=1e-5)


# ------------------------------------------------------------------ the masked distribution
def test_masked_actions_are_never_sampled():
    gen = torch.Generator().manual_seed(0)
    b, a = 64, 50
    logits = torch.randn(b, a, generator=gen) * 5
    mask = torch.rand(b, a, generator=gen) < 0.2
    mask[:, 0] = True
    logits[~mask] = 1e30           # huge logits on illegal entries change nothing
    dist = MaskedCategorical(logits, mask)
    for _ in range(300):
        s = dist.sample(gen)
        assert bool(mask[torch.arange(b), s].all())
        e = epsilon_greedy(dist, 0.5, gen)
        assert bool(mask[torch.arange(b), e].all())
    assert torch.isfinite(dist.entropy()).all() and torch.isfinite(dist.log_probs).all()
    assert float(dist.probs[~mask].abs().max()) == 0.0


def test_sampling_frequencies_follow_the_probabilities():
    gen = torch.Generator().manual_seed(1)
    dist = MaskedCategorical(t([[0.0, LN3, 5.0]]).repeat(20000, 1), t([[1, 1, 0]], torch.bool).repeat(20000, 1))
    counts = torch.bincount(dist.sample(gen), minlength=3).tolist()
    assert counts[2] == 0
    assert counts[1] / 20000 == pytest.approx(0.75, abs=0.02)


def test_entropy_is_finite_without_legal_actions_and_zero_with_one():
    dist = MaskedCategorical(t([[1.0, 2.0], [1.0, 2.0]]), t([[0, 0], [0, 1]], torch.bool))
    h = dist.entropy()
    assert torch.isfinite(h).all() and float(h[0]) == 0.0 and float(h[1]) == 0.0
    assert dist.has_legal.tolist() == [False, True]


def test_a_learner_never_picks_an_illegal_base_action():
    codec = GridCodec((14, 11, 9), 384)
    torch.manual_seed(0)
    for algo in ("sac", "a2c"):
        learner = build_learner(algo, codec, NetworkConfig(channels=4, conv_layers=1, fc_width=8),
                                LearnerConfig(epsilon=0.5))
        rng = np.random.default_rng(0)
        obs = []
        for _ in range(16):
            mask = (rng.random(384) < 0.05).astype(np.int8)
            mask[rng.integers(384)] = 1
            obs.append(GridObservation(rng.random((14, 11, 9)).astype(np.float32), mask))
        batch = codec.collate(obs)
        gen = torch.Generator().manual_seed(0)
        for mode in ("explore", "sample", "greedy"):
            for _ in range(20):
                k = learner.act(batch, mode, gen)
                chosen = batch.actions[torch.arange(16), k]
                assert all(obs[i].mask[int(c)] == 1 for i, c in enumerate(chosen))


# ------------------------------------------------------------------ networks
def small_net(**kw):
    return NetworkConfig(**{"channels": 6, "conv_layers": 1, "fc_layers": 2, "fc_width": 10, **kw})


@pytest.mark.parametrize("mean", ["all", "legal"])
def test_candidate_heads_equal_the_full_output_layer(mean):
    torch.manual_seed(0)
    shape, n = (6, 11, 9), 200
    x = torch.randn(5, *shape)
    masks = np.random.default_rng(0).random((5, n)) < 0.1
    actions, mask = GridCodec.candidates(masks)
    for net in (PolicyCNN(shape, n, small_net()), QCNN(shape, n, small_net(dueling_mean=mean)),
                QCNN(shape, n, small_net(dueling=False))):
        net.eval()
        sparse = net(Observations(x, mask, actions))
        if mean == "legal" and isinstance(net, QCNN) and net.dueling:
            full = net(Observations(x, torch.from_numpy(masks), None))
        else:
            full = net(Observations(x, torch.ones(5, n, dtype=torch.bool), None))
        assert sparse.shape == actions.shape and full.shape == (5, n)
        gathered = full.gather(1, actions)
        assert torch.allclose(sparse[mask], gathered[mask], atol=1e-5)


def test_dueling_advantage_has_zero_mean_over_all_actions():
    torch.manual_seed(0)
    net = QCNN((6, 11, 9), 50, small_net())
    net.eval()
    x = torch.randn(3, 6, 11, 9)
    q = net(Observations(x, torch.ones(3, 50, dtype=torch.bool), None))
    v = net.v_head(net.v_fc(net.trunk(x)))
    assert torch.allclose(q.mean(-1, keepdim=True), v, atol=1e-5)


def test_trunk_size_and_too_small_grid():
    trunk = CNNTrunk((14, 21, 16), 8, 4, batch_norm=True)
    assert trunk(torch.zeros(2, 14, 21, 16)).shape == (2, 8 * (21 - 10) * (16 - 10))
    with pytest.raises(ValueError, match="do not fit"):
        CNNTrunk((14, 11, 9), 8, 4, batch_norm=False)


def test_soft_update_moves_weights_and_batchnorm_buffers():
    online, target = nn.Sequential(nn.Linear(2, 2), nn.BatchNorm1d(2)), nn.Sequential(nn.Linear(2, 2), nn.BatchNorm1d(2))
    online[1].running_mean.fill_(4.0)
    online[1].num_batches_tracked.fill_(7)
    w_t, w_o = target[0].weight.detach().clone(), online[0].weight.detach().clone()
    soft_update(target, online, 0.25)
    assert torch.allclose(target[0].weight, 0.75 * w_t + 0.25 * w_o)
    assert torch.allclose(target[1].running_mean, torch.full((2,), 1.0))
    assert int(target[1].num_batches_tracked) == 7


# ------------------------------------------------------------------ replay buffers
def grid_env(setup="quick", encoder="oi"):
    return AssemblyEnv(make_config(setup, encoder=encoder))


def rollout(env, n, seed=0):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out = []
    while len(out) < n:
        mask = obs["action_mask"]
        a = int(rng.choice(np.flatnonzero(mask)))
        state = env.state
        nxt, r, term, trunc, _ = env.step(a)
        out.append((obs, state, a, r, nxt, env.state, term))
        obs = env.reset()[0] if term or trunc else nxt
    return out


@pytest.mark.parametrize("setup,encoder", [("quick", "oi"), ("exp5.1", "od"), ("exp5.2", "od")])
def test_grid_codec_stores_observations_exactly(setup, encoder):
    env = grid_env(setup, encoder)
    codec = GridCodec(env.observation_space["observation"].shape, env.action_set.n, grid_channel_scale(env.encoder))
    assert codec.store_dtype == np.int8
    buf = GridReplayBuffer(codec, 64, seed=0)
    steps = rollout(env, 20)
    for obs, _, a, r, nxt, _, term in steps:
        buf.add(GridObservation(obs["observation"], obs["action_mask"]), codec.position(obs["action_mask"], a), r,
                GridObservation(nxt["observation"], nxt["action_mask"]), term)
    batch = buf.sample(20)
    x = batch.obs.inputs.numpy()
    originals = np.stack([s[0]["observation"] for s in steps])
    for row in x:
        assert np.any(np.all(originals == row, axis=(1, 2, 3)))   # bit-exact
    # the learner action points at the base action that was taken
    for b in range(20):
        base = int(batch.obs.actions[b, batch.action[b]])
        assert bool(batch.obs.mask[b, batch.action[b]])
        assert any(base == s[2] for s in steps)


def test_grid_buffer_is_preallocated_bounded_and_samples_without_replacement():
    codec = GridCodec((14, 11, 9), 384, np.ones(14))
    buf = GridReplayBuffer(codec, capacity=50, seed=0)
    expected = 50 * (2 * 14 * 11 * 9 * 1 + 2 * 48 + 4 + 4 + 1)
    assert buf.nbytes == expected
    mask = np.zeros(384, np.int8)
    mask[[5, 17]] = 1
    o = GridObservation(np.zeros((14, 11, 9), np.float32), mask)
    for i in range(130):
        buf.add(o, i % 2, float(i), o, False)
        assert buf.nbytes == expected
    assert len(buf) == 50
    batch = buf.sample(50)
    assert sorted(batch.reward.tolist()) == [float(i) for i in range(80, 130)]   # the newest 50, each once
    for _ in range(20):
        r = buf.sample(30).reward.tolist()
        assert len(set(r)) == 30
    with pytest.raises(ValueError, match="without replacement"):
        buf.sample(51)
    assert batch.obs.actions.shape == (50, 2) and batch.obs.actions[0].tolist() == [5, 17]


def test_candidates_from_packed_masks_equal_the_unpacked_ones():
    codec = GridCodec((1, 1, 1), 25_920)
    masks = np.random.default_rng(0).random((32, 25_920)) < 0.002
    masks[3] = False                       # a terminal state: no legal action
    packed = np.stack([codec.pack_mask(m) for m in masks])
    a1, m1 = GridCodec.candidates(masks)
    a2, m2 = codec.candidates_packed(packed)
    assert torch.equal(a1, a2) and torch.equal(m1, m2)
    assert m1.sum(1).tolist() == masks.sum(1).tolist() and not bool(m1[3].any())
    for b in range(32):
        assert a1[b][m1[b]].tolist() == np.flatnonzero(masks[b]).tolist()


def test_grid_buffer_state_dict_roundtrip_continues_identically():
    codec = GridCodec((2, 3, 3), 16, np.ones(2))
    a, b = GridReplayBuffer(codec, 10, seed=3), GridReplayBuffer(codec, 10, seed=99)
    mask = np.ones(16, np.int8)
    for i in range(13):
        a.add(GridObservation(np.full((2, 3, 3), i % 2, np.float32), mask), i % 16, float(i),
              GridObservation(np.zeros((2, 3, 3), np.float32), mask), i % 3 == 0)
    b.load_state_dict(a.state_dict())
    for _ in range(3):
        x, y = a.sample(6), b.sample(6)
        assert torch.equal(x.reward, y.reward) and torch.equal(x.obs.inputs, y.obs.inputs)


def graph_samples(n, setup="exp5.1"):
    from drystone.encoders.graph import GraphEncoder

    env = AssemblyEnv(make_config(setup, encoder="none"))
    enc, enc_u = GraphEncoder(env.action_set, undirected=False), GraphEncoder(env.action_set)
    codec = GraphCodec(env.action_set)
    out = []
    for obs, state, a, r, nxt, nstate, term in rollout(env, n):
        g = codec.from_hetero(enc(state, obs["action_mask"]))
        g2 = codec.from_hetero(enc(nstate, nxt["action_mask"]))
        out.append((g, enc_u(state, obs["action_mask"]), int(np.searchsorted(g.action_index, a)), r, g2, term))
    return codec, out


def test_graph_collate_equals_torch_geometric_batch():
    from torch_geometric.data import Batch

    codec, samples = graph_samples(24)
    batch = codec.collate([s[0] for s in samples]).inputs
    ref = Batch.from_data_list([s[1] for s in samples])
    for nt in codec.node_types:
        for key in ("x", "batch", "ptr"):
            assert torch.equal(getattr(batch[nt], key), getattr(ref[nt], key)), (nt, key)
    assert sorted(batch.edge_types) == sorted(ref.edge_types)
    for et in ref.edge_types:
        assert torch.equal(batch[et].edge_index, ref[et].edge_index), et


def test_graph_buffer_bounded_fifo_roundtrip_and_without_replacement():
    codec, samples = graph_samples(40)
    rec = [len(codec.pack(s[0])) + len(codec.pack(s[4])) for s in samples]
    arena = 4 * int(sum(rec[:12]))            # room for about 12 transitions
    buf = GraphReplayBuffer(codec, capacity=30, max_bytes=arena, seed=0)
    size = buf.nbytes
    for i, (g, _, a, _, g2, term) in enumerate(samples):
        buf.add(g, a, float(i), g2, term)
        assert buf.nbytes == size
        held = sorted(buf.reward[(buf.tail + np.arange(len(buf))) % buf.capacity].tolist())
        assert held == [float(j) for j in range(i - len(buf) + 1, i + 1)]     # the newest, in order
    assert 6 <= len(buf) <= 13
    batch = buf.sample(len(buf))
    ids = [int(r) for r in batch.reward.tolist()]
    assert len(set(ids)) == len(ids)
    ref = codec.collate([samples[i][0] for i in ids])
    assert torch.equal(batch.obs.inputs["new_block"].x, ref.inputs["new_block"].x)
    assert torch.equal(batch.obs.mask, ref.mask)
    other = GraphReplayBuffer(codec, capacity=30, max_bytes=arena, seed=5)
    other.load_state_dict(buf.state_dict())
    for i, (g, _, a, _, g2, term) in enumerate(samples[:5]):
        buf.add(g, a, 100.0 + i, g2, term)
        other.add(g, a, 100.0 + i, g2, term)
    assert torch.equal(buf.sample(5).reward, other.sample(5).reward)


def test_graph_network_one_value_per_action_node():
    codec, samples = graph_samples(10)
    torch.manual_seed(0)
    net = GraphNet(codec.feature_dims, codec.metadata, NetworkConfig(gnn_layers=2, gnn_hidden=8))
    graphs = [s[0] for s in samples] + [s[4] for s in samples if s[5]]   # terminal graphs have no actions
    obs = codec.collate(graphs)
    out = net(obs)
    counts = [g.n_actions for g in graphs]
    assert out.shape == (len(graphs), max(counts))
    assert obs.mask.sum(1).tolist() == counts
    assert torch.all(out[~obs.mask] == 0)
    sac = build_learner("sac", codec, NetworkConfig(gnn_layers=2, gnn_hidden=8), LearnerConfig())
    k = sac.act(codec.collate([samples[0][0]]), "sample", torch.Generator().manual_seed(0))
    assert 0 <= int(k) < samples[0][0].n_actions


# ------------------------------------------------------------------ the fast update equals the plain one
def random_grid_batch(seed, b=16, shape=(6, 13, 11), n=500):
    """A transition batch of random 0/1 grids, ~15 legal actions per state, ~30 % terminal."""
    gen = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    terminal = rng.random(b) < 0.3

    def observations(dead):
        masks = rng.random((b, n)) < 0.03
        masks[:, rng.integers(n)] = True
        masks[dead] = False
        actions, mask = GridCodec.candidates(masks)
        return Observations(torch.rand(b, *shape, generator=gen).round(), mask, actions)

    obs, nxt = observations(np.zeros(b, bool)), observations(terminal)
    action = torch.from_numpy((rng.random(b) * obs.mask.sum(1).numpy()).astype(np.int64))
    reward = torch.from_numpy(rng.normal(size=b).astype(np.float32))
    return TransitionBatch(obs, action, reward, nxt, torch.from_numpy(terminal))


def grid_sac(seed=0):
    """A small dueling, batch-normalised SAC whose targets differ from its critics."""
    torch.manual_seed(seed)
    sac = build_learner("sac", GridCodec((6, 13, 11), 500), small_net(channels=4, fc_width=8),
                        LearnerConfig(batch_size=16, lr=1e-3, tau=0.1, max_grad_norm=0.05, critic_max_grad_norm=0.5))
    with torch.no_grad():
        for p in sac.targets.parameters():
            p.add_(0.05 * torch.randn(p.shape))
    return sac


def mismatch(a, b, ma, mb):
    """Largest difference between two learners' metrics (relative) and state (absolute): ``(metrics,
    state)``."""
    metrics = max(abs(ma[k] - mb[k]) / max(1.0, abs(mb[k])) for k in mb)
    sa, sb = a.state_dict()["modules"], b.state_dict()["modules"]
    assert sa.keys() == sb.keys() and list(ma) == list(mb)
    state = max(float((sa[k].double() - sb[k].double()).abs().max()) for k in sa)
    return metrics, state


STATE_TOLERANCE = 1e-5
"""How far the two update paths' parameters may drift apart: 1 % of one NAdam step at lr 1e-3.  A step is
``lr · m̂ / (√v̂ + ε)``; for a weight whose gradient is of the order of ``ε`` = 1e-8 (the weights before a
BatchNorm get such gradients, their terms cancel) its size rests on the gradient's last digits, which the
grouped convolutions and the reference's separate ones round differently from one CPU to another (an
AMD EPYC: 1.4e-6, 0.14 % of a step; 1e-6 passed on the machine the test was written on).  A wrong
gradient or step moves weights by a whole step (1e-3)."""


def test_sac_update_equals_the_reference_update():
    """Three updates of the optimised ``update`` and of ``_reference_update`` (the plain code path:
    separate forwards, one backward per critic, torch's NAdam, autograd of the output layers) from
    the same learner: losses and metrics agree to 1e-6 (relative), parameters, BatchNorm statistics and
    targets to :data:`STATE_TOLERANCE`."""
    import copy

    fast = grid_sac()
    ref = copy.deepcopy(fast)
    for i in range(3):
        batch = random_grid_batch(i)
        m_fast, m_ref = fast.update(batch), ref._reference_update(batch)
        for key in ("critic_loss_0", "critic_loss_1", "actor_loss", "alpha_loss"):
            assert m_fast[key] == pytest.approx(m_ref[key], rel=1e-6, abs=1e-7), (i, key)
        metrics, state = mismatch(fast, ref, m_fast, m_ref)
        assert metrics < 1e-6 and state < STATE_TOLERANCE, (i, metrics, state)
    for o_fast, o_ref in zip([fast.opt_actor, *fast.opt_critics], [ref.opt_actor, *ref.opt_critics]):
        for s_fast, s_ref in zip(o_fast.state.values(), o_ref.state.values()):
            assert float(s_fast["step"]) == float(s_ref["step"]) == 3.0
            assert torch.allclose(s_fast["exp_avg_sq"], s_ref["exp_avg_sq"], rtol=1e-4, atol=1e-12)


def test_the_update_comparison_catches_a_swapped_target_critic():
    """The comparison above can fail: bootstrapping from the online critics instead of the targets
    moves the losses by far more than its tolerance."""
    import copy

    good = grid_sac()
    swapped = copy.deepcopy(good)
    swapped.targets = swapped.critics        # g(s′) in place of g′(s′)
    batch = random_grid_batch(0)
    m_ref, m_swapped = good._reference_update(batch), swapped.update(batch)
    assert abs(m_swapped["critic_loss_0"] - m_ref["critic_loss_0"]) > 1e-3
    metrics, state = mismatch(swapped, good, m_swapped, m_ref)
    assert metrics > 1e-3 and state > 100 * STATE_TOLERANCE


def _exact_sqrt(tensors):
    """``torch._foreach_sqrt`` correctly rounded (through float64), as the compiled NAdam computes it."""
    return [t.double().sqrt().float() for t in tensors]


@pytest.mark.parametrize("block", ["parallel", "serial", "fused"])
def test_blocked_nadam_equals_torch_nadam_and_shares_its_state_dict(block, monkeypatch):
    """Block by block: torch's NAdam bit for bit.  Compiled (numba): torch's NAdam with a correctly
    rounded square root bit for bit, and torch's own to a few ulp."""
    from drystone.agents import common
    from drystone.agents.common import BLOCK_ELEMENTS, SERIAL_BLOCK_ELEMENTS, BlockedNAdam

    size = BLOCK_ELEMENTS if block == "parallel" else SERIAL_BLOCK_ELEMENTS
    monkeypatch.setattr(common, "block_elements", lambda: size)
    if block == "fused":
        pytest.importorskip("numba", reason="the compiled NAdam needs numba (pip install -e '.[learn]')")
        assert common.fused_nadam() is not None
        monkeypatch.setattr(torch, "_foreach_sqrt", _exact_sqrt)   # what torch's NAdam calls
    else:
        monkeypatch.setattr(BlockedNAdam, "fused", False)
    shapes = [(3 * size // 64 + 5, 64), (7,), (4, 3, 3, 3), ()]
    for wd, decoupled in [(1e-4, False), (0.0, False), (1e-2, True)]:
        torch.manual_seed(0)
        ps = [nn.Parameter(torch.randn(s)) for s in shapes]
        qs = [nn.Parameter(p.detach().clone()) for p in ps]
        plain = torch.optim.NAdam(ps, lr=1e-3, weight_decay=wd, decoupled_weight_decay=decoupled, foreach=True)
        blocked = BlockedNAdam(qs, lr=1e-3, weight_decay=wd, decoupled_weight_decay=decoupled, foreach=True)
        for step in range(3):
            for p, q in zip(ps, qs):
                g = torch.randn(p.shape)
                if p.dim() == 4 and step == 1:      # a channels-last gradient takes the unblocked path
                    g = g.contiguous(memory_format=torch.channels_last)
                p.grad, q.grad = g.clone(), g.clone()
            qs[1].grad = ps[1].grad = None if step == 2 else ps[1].grad    # a parameter without gradient
            plain.step()
            blocked.step()
        assert all(torch.equal(p, q) for p, q in zip(ps, qs)), (wd, decoupled)
        a, b = plain.state_dict(), blocked.state_dict()
        assert a["state"].keys() == b["state"].keys()
        for i in a["state"]:
            assert all(torch.equal(a["state"][i][k], b["state"][i][k]) for k in a["state"][i])
        again = torch.optim.NAdam(qs, lr=1e-3, weight_decay=wd, decoupled_weight_decay=decoupled, foreach=True)
        again.load_state_dict(blocked.state_dict())            # either loads the other's
        for p, q in zip(ps, qs):
            p.grad = q.grad = torch.ones(p.shape)
        plain.step()
        again.step()
        assert all(torch.equal(p, q) for p, q in zip(ps, qs))


@pytest.mark.parametrize("kind", ["policy", "dueling", "legal", "plain"])
def test_fast_network_paths_equal_plain_autograd(kind):
    """Stacked trunks, channels-last convolutions and the output layer's own backward give the
    outputs, gradients and BatchNorm statistics of the plain modules (train and eval mode)."""
    import copy

    from drystone.agents.networks import forward_many, plain_kernels

    shape, n = (6, 13, 11), 300
    cfg = {"policy": small_net(), "dueling": small_net(), "legal": small_net(dueling_mean="legal"),
           "plain": small_net(dueling=False)}[kind]
    torch.manual_seed(0)
    nets = [PolicyCNN(shape, n, cfg) if kind == "policy" else QCNN(shape, n, cfg) for _ in range(3)]
    batch = random_grid_batch(1, b=7, shape=shape, n=n).obs
    for training in (True, False):
        for net in nets:
            net.train(training)
        ref = copy.deepcopy(nets)
        weights = torch.randn(len(nets), *batch.actions.shape)
        outs = forward_many(nets, batch)
        sum((w * o).sum() for w, o in zip(weights, outs)).backward()
        with plain_kernels(*ref):
            plain = [r(batch) for r in ref]
            sum((w * o).sum() for w, o in zip(weights, plain)).backward()
        for o, r in zip(outs, plain):
            assert torch.allclose(o, r, rtol=1e-5, atol=1e-6)
        for net, r in zip(nets, ref):
            for (name, p), q in zip(net.named_parameters(), r.parameters()):
                diff, scale = float((p.grad - q.grad).abs().max()), float(q.grad.abs().max())
                assert diff <= 1e-5 * scale, (training, name, diff, scale)
                p.grad = q.grad = None
            for b1, b2 in zip(net.buffers(), r.buffers()):
                assert torch.allclose(b1.float(), b2.float(), rtol=1e-5, atol=1e-7)


def test_clip_and_norm_equals_clip_grad_norm():
    from drystone.agents.common import clip_and_norm

    for max_norm in (None, 0.1, 100.0):
        torch.manual_seed(0)
        a, b = nn.Linear(5, 3), nn.Linear(5, 3)
        b.load_state_dict(a.state_dict())
        x = torch.randn(4, 5)
        a(x).sum().backward()
        b(x).sum().backward()
        norm = clip_and_norm(a, max_norm)
        ref = torch.nn.utils.clip_grad_norm_(list(b.parameters()), max_norm if max_norm is not None else math.inf)
        assert norm == pytest.approx(float(ref), rel=1e-6)
        assert all(torch.equal(p.grad, q.grad) for p, q in zip(a.parameters(), b.parameters()))


def test_configure_threads_before_and_after_importing_torch():
    import subprocess
    import sys

    before = ("import os, sys\nfrom drystone.threads import configure_threads\n"
              "os.environ.pop('OMP_WAIT_POLICY', None)\n"
              "n = configure_threads(1)\nassert 'torch' not in sys.modules\n"
              "import torch\n"
              "print(n, os.environ['OMP_NUM_THREADS'], os.environ['OMP_WAIT_POLICY'], torch.get_num_threads())")
    after = ("import torch\nfrom drystone.threads import configure_threads\n"
             "print(configure_threads(1), torch.get_num_threads())")
    out = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
           for code in (before, after)]
    assert out == [["1", "1", "PASSIVE", "1"], ["1", "1"]]
    from drystone.threads import configure_threads

    with pytest.raises(ValueError, match=">= 1"):
        configure_threads(0)


def test_compiled_nadam_step_counts_as_an_in_place_change():
    """The compiled step writes through numpy; a backward through a graph that saved the old weights
    must still fail as it does after torch's own in-place step."""
    pytest.importorskip("numba", reason="the compiled NAdam needs numba (pip install -e '.[learn]')")
    from drystone.agents.common import BlockedNAdam

    w = nn.Parameter(torch.randn(8, 4))
    loss = (w * w).sum()                        # saves w for the backward
    w.grad = torch.ones_like(w)
    before = w._version
    BlockedNAdam([w], lr=1e-3).step()
    assert w._version > before
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        loss.backward()
