"""The ``oi-local-span`` encoder: the ``oi-local`` window plus three constant channels that say how far
the landing is (the span to bridge, the span bridged, the far ground's height), measured from the last
block (``drystone.encoders.grid.span_features``)."""

from __future__ import annotations

import numpy as np
import pytest

import drystone.envs as de
from drystone.agents.codecs import GridCodec, grid_channel_scale
from drystone.encoders.grid import (
    SPAN_EDGES,
    SPAN_ROWS,
    OrderIndependentGrid,
    TipCentredGrid,
    grid_encoder,
    progress_features,
    span_features,
)
from drystone.tasks.layouts import lifted_task, make_gap, shifted_task


def _env(encoder: str = "oi-local-span") -> de.AssemblyEnv:
    return de.AssemblyEnv(de.make_config("exp5.3").with_(encoder=encoder))


@pytest.mark.parametrize("gap", [1, 7, 12, 13, 19])
def test_the_empty_task_of_gap_g_has_g_plus_one_edges_to_bridge(gap):
    """exp 5.3: the start ground is one triangle, the far ground's nearest cell centroid lies
    ``g + 1`` edges from it, level with it; nothing is bridged yet."""
    env = _env()
    env.reset(seed=0, options={"task": make_gap(env.config.layout, gap)})
    assert span_features(env.state).tolist() == [(gap + 1) / SPAN_EDGES, 0.0, 0.0]


def test_lifting_a_ground_changes_only_the_height_feature():
    """A raised ground keeps its place in the plane (``lifted_task``), so only the far ground's height
    relative to the last element changes: −rows for a raised start ground, +rows for a raised landing."""
    env = _env()
    task = make_gap(env.config.layout, 8)
    env.reset(seed=0, options={"task": task})
    flat = span_features(env.state)
    for rows in (4, -6):
        env.reset(seed=0, options={"task": lifted_task(task, rows)})
        lifted = span_features(env.state)
        assert lifted[:2].tolist() == flat[:2].tolist()
        assert lifted[2] == pytest.approx(-rows / SPAN_ROWS)


def _rollout_features(task, actions) -> list[list[float]]:
    env = _env()
    env.reset(seed=0, options={"task": task})
    out = [span_features(env.state).tolist()]
    for a in actions:
        env.step(a)
        out.append(span_features(env.state).tolist())
    return out


def test_the_features_follow_the_blocks_and_ignore_a_translation():
    """Along a random episode the features change as the blocks advance (the span to bridge falls by
    what the blocks cover) and the same placements on the task shifted three cells left give the same
    numbers (the actions are relative to the last block)."""
    env = _env()
    task = make_gap(env.config.layout, 10)
    rng = np.random.default_rng(5)
    actions: list[int] = []
    while len(actions) < 4:  # placements after which the structure still stands
        env.reset(seed=0, options={"task": task})
        for a in actions:
            env.step(a)
        for a in rng.permutation(env.unwrapped.legal_actions()):
            trial = _env()
            trial.reset(seed=0, options={"task": task})
            for b in actions:
                trial.step(b)
            if not trial.step(int(a))[2]:
                actions.append(int(a))
                break
        else:
            break
    assert len(actions) >= 2
    here = _rollout_features(task, actions)
    assert len({tuple(f) for f in here}) > 1
    assert _rollout_features(shifted_task(task, -3), actions) == here


@pytest.mark.parametrize("encoder,features", [("oi-local-span", span_features),
                                              ("oi-local-progress", progress_features)])
def test_the_window_is_oi_local_plus_three_constant_channels_stored_exactly(encoder, features):
    """The first 15 channels are ``oi-local``'s; the last three equal the features on the grid's
    cells in view and 0 elsewhere; the replay's codec stores the observation exactly as int8."""
    env = _env(encoder)
    local = grid_encoder("oi-local", 30, 2, 2)
    w, h = env.config.layout.width, env.config.layout.height
    shape = env.observation_space["observation"].shape
    assert shape == (18, 17, h + 1)
    codec = GridCodec(shape, env.action_space.n, grid_channel_scale(env.encoder))
    assert codec.store_dtype == np.int8
    rng = np.random.default_rng(2)
    env.reset(seed=2)
    for _ in range(80):
        x = env.encoder(env.state)
        assert np.array_equal(x[:15], local(env.state))
        inside = x[14] == 1.0
        for c, v in zip(range(15, 18), features(env.state), strict=True):
            assert np.all(x[c][inside] == v) and np.all(x[c][~inside] == 0.0)
        assert np.array_equal(codec.decompress(codec.compress(x)[None])[0].numpy(), x)
        _, _, term, trunc, _ = env.step(int(rng.choice(env.unwrapped.legal_actions())))
        if term or trunc:
            env.reset()


def test_the_progress_features_are_the_same_halfway_across_any_gap():
    """``oi-local-progress``: 0 of the span bridged at every empty task, a landing level with the
    start (no height), and the span shares of the distance features, rounded to 1/64."""
    env = _env("oi-local-progress")
    for gap in (3, 12, 19):
        env.reset(seed=0, options={"task": make_gap(env.config.layout, gap)})
        assert progress_features(env.state).tolist() == [0.0, 0.0, 0.0]
    task = make_gap(env.config.layout, 9)
    env.reset(seed=0, options={"task": lifted_task(task, -4)})  # the landing 4 rows up
    assert progress_features(env.state).tolist() == [0.0, round(64 * 4 / 10) / 64, 4 / SPAN_ROWS]
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    for _ in range(60):
        to_go, done = (span_features(env.state)[:2] * SPAN_EDGES).tolist()
        total = max(done, 0) + max(to_go, 0)
        share = progress_features(env.state)[0]
        assert share == pytest.approx(max(done, 0) / total if total > 0 else 1.0, abs=1 / 128)
        _, _, term, trunc, _ = env.step(int(rng.choice(env.unwrapped.legal_actions())))
        if term or trunc:
            env.reset()


def test_an_unknown_span_kind_is_refused():
    with pytest.raises(ValueError, match="span must be one of distances, fractions"):
        TipCentredGrid(OrderIndependentGrid(), 8, span="yes")
