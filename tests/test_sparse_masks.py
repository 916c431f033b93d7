"""Sparse masks (issue 14): ``info["legal_actions"]`` and the dense mask built from it agree with each
other and with a straightforward enumeration of the action set, in every mode, centralized and
decentralized; the grid encoders agree with a per-element reference; returned arrays are never
written to afterwards; the upstream checkers pass with the sparse form on."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drystone.envs as de
from drystone.encoders.grid import OrderDependentGrid, OrderIndependentGrid
from drystone.game import ActionSet, BuildState, Decoded
from drystone.sim import PlacementStatus
from drystone.sim.structure import Structure
from drystone.tasks.layouts import MultiGap, Obstacles, RandomGap

CENTRAL = {
    "quick: last block": de.make_config("quick"),
    "exp5.3: last block + collision removal": de.make_config("exp5.3", remove_colliding=True),
    "exp5.2: any support + collision removal": de.make_config("exp5.2"),
    "exp5.2: any support, no collision removal": de.make_config("exp5.2", remove_colliding=False),
    "exp5.3: any support + collision removal (2 MB mask)": de.make_config("exp5.3", mode="any",
                                                                          remove_colliding=True),
    "obstacles, three grounds, any support + collision removal": de.make_config(
        "exp5.1", layout=Obstacles(MultiGap(20, 15), count=6), mode="any", remove_colliding=True,
        max_blocks=10),
}
PARALLEL = {
    "exp5.2": de.make_config("exp5.2"),
    "quick: last block": de.make_config("quick"),
    "exp5.3: last block + collision removal": de.make_config("exp5.3", remove_colliding=True),
    "obstacles, any support + collision removal": de.make_config(
        "exp5.1", layout=Obstacles(RandomGap(), count=5), mode="any", remove_colliding=True, max_blocks=10),
}


def reference_legal(aset: ActionSet, s: Structure, robot: int, start_ground: int, remove_colliding: bool) -> list[int]:
    """Every (support, new shape, k, j, i) whose two sides exist, placed by ``relative_offset`` and, with
    collision removal, kept when ``check_cells`` says it fits; plus *stay* in the per-robot set."""
    if aset.mode == "last":
        supports = [len(s.elements) - 1] if s.n_blocks else [start_ground]
    else:
        supports = list(range(min(len(s.elements), s.n_grounds + aset.max_blocks)))
    out = []
    for e in supports:
        u = aset.support_type(s, e)
        support_shape = aset.support_shapes[u]
        for t, shape in enumerate(aset.block_shapes):
            for k in range(6):
                for j in range(len(support_shape.sides_by_orientation[(k + 3) % 6])):
                    for i in range(len(shape.sides_by_orientation[k])):
                        offset = s.relative_offset(e, j, shape, i, k)
                        cells = shape.cells + np.array([offset[0], offset[1], 0])
                        if remove_colliding and s.check_cells(cells) is not PlacementStatus.OK:
                            continue
                        out.append(aset.encode(s, Decoded(robot, False, e, u, t, j, i, k)))
    if aset.per_robot:
        out.append(aset.stay_index)
    return sorted(out)


def check_sparse(legal: np.ndarray, *masks: np.ndarray) -> None:
    assert legal.dtype == np.int64 and legal.ndim == 1
    assert not legal.flags.writeable
    assert np.all(np.diff(legal) > 0), "sorted, no repeats"
    for m in masks:
        assert m.dtype == np.int8
        assert np.array_equal(np.flatnonzero(m), legal)


@pytest.mark.parametrize("name", list(CENTRAL))
def test_central_legal_actions_match_the_mask_and_the_reference(name: str) -> None:
    cfg = CENTRAL[name].with_(legal_actions_info=True)
    env = de.AssemblyEnv(cfg)
    aset = env.action_set
    rng = np.random.default_rng(0)
    big = aset.n > 1_000_000
    obs, info = env.reset(seed=1)
    checked = terminals = 0
    for step in range(60 if big else 150):
        check_sparse(info["legal_actions"], obs["action_mask"], info["action_mask"])
        assert info["legal_actions"] is env.legal_actions()
        st = env.state
        assert st is not None
        if not st.done and (not big or step % 4 == 0):
            ref = reference_legal(aset, st.structure, st.robot, st.task.start_ground, cfg.remove_colliding)
            assert info["legal_actions"].tolist() == ref
            assert np.array_equal(env.observe(st)["action_mask"], obs["action_mask"])
            checked += 1
        legal = info["legal_actions"]
        action = int(rng.choice(legal)) if len(legal) and rng.random() > 0.05 else int(rng.integers(aset.n))
        before = obs["action_mask"].copy()
        kept = obs
        obs, _, term, trunc, info = env.step(action)
        assert np.array_equal(kept["action_mask"], before), "a returned mask is never written to afterwards"
        if term:
            assert len(info["legal_actions"]) == 0 and not obs["action_mask"].any()
            terminals += 1
        if term or trunc:
            check_sparse(info["legal_actions"], obs["action_mask"], info["action_mask"])
            obs, info = env.reset()
    assert checked >= 10 and terminals >= 2


@pytest.mark.parametrize("name", list(PARALLEL))
def test_parallel_legal_actions_match_the_masks_and_the_reference(name: str) -> None:
    cfg = PARALLEL[name].with_(legal_actions_info=True)
    env = de.AssemblyParallelEnv(cfg)
    aset = env.action_set
    rng = np.random.default_rng(3)
    obs, infos = env.reset(seed=4)
    checked = 0
    for _ in range(100):
        st = env.state
        assert st is not None
        for r, a in enumerate(env.possible_agents):
            legal = infos[a]["legal_actions"]
            check_sparse(legal, obs[a]["action_mask"], infos[a]["action_mask"])
            assert legal is env.legal_actions(a)
            if not st.done:
                assert legal.tolist() == reference_legal(aset, st.structure, r, st.task.start_ground,
                                                         cfg.remove_colliding)
                checked += 1
        acts = {a: int(rng.choice(infos[a]["legal_actions"])) if rng.random() > 0.05
                else int(rng.integers(aset.n)) for a in env.agents}
        kept = {a: obs[a]["action_mask"].copy() for a in env.agents}
        old = obs
        obs, _, terms, _, infos = env.step(acts)
        assert all(np.array_equal(old[a]["action_mask"], kept[a]) for a in kept)
        if any(terms.values()):
            assert all(len(infos[a]["legal_actions"]) == 0 for a in env.possible_agents)
        if not env.agents:
            obs, infos = env.reset()
    assert checked >= 20


def test_the_sparse_form_is_off_by_default_and_always_a_method() -> None:
    env = de.AssemblyEnv(de.make_config("exp5.2"))
    obs, info = env.reset(seed=0)
    assert "legal_actions" not in info
    assert np.array_equal(env.legal_actions(), np.flatnonzero(obs["action_mask"]))
    penv = de.parallel_env("exp5.2")
    pobs, pinfos = penv.reset(seed=0)
    assert "legal_actions" not in pinfos["robot_0"]
    assert np.array_equal(penv.legal_actions("robot_1"), np.flatnonzero(pobs["robot_1"]["action_mask"]))
    with pytest.raises(ValueError):
        penv.legal_actions("robot_9")


def test_mask_is_built_from_the_legal_set() -> None:
    aset = de.AssemblyEnv(de.make_config("exp5.2")).action_set
    task = de.make_config("exp5.2").layout.sample(np.random.default_rng(2))
    legal = aset.legal(task.structure, 1, task.start_ground, True)
    mask = aset.mask(task.structure, 1, task.start_ground, True)
    assert np.array_equal(np.flatnonzero(mask), legal)
    assert np.array_equal(aset.mask_of(legal), mask)
    assert mask is not aset.mask(task.structure, 1, task.start_ground, True)  # a fresh array each call
    again = pickle.loads(pickle.dumps(aset))  # the per-element cache (weak references) is not pickled
    assert np.array_equal(again.legal(task.structure, 1, task.start_ground, True), legal)


# ---------------------------------------------------------------- encoders against a reference
def reference_grid(s: Structure, kind: str, max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> np.ndarray:
    """The encodings of facts §7.1–7.2 written cell by cell."""
    w, h = s.width, s.height
    g = s.n_grounds
    holder = {b + g: n for n, b in enumerate(s.holds) if b >= 0}
    region = s.region
    last = len(s.elements) - 1 if s.n_blocks else -1
    occ = s.occupancy()
    channels = (6 if kind == "od" else 14) + (2 if obstacles else 0)
    out = np.zeros((channels, w + 1, h + 1), dtype=np.float64)
    for x in range(w + 1):
        for y in range(h + 1):
            for r in range(2):
                e = int(occ[x, y, r]) if x < w and y < h else -1
                ident = -1 if e < 0 else (0 if e < g else e - g + 1)
                hold = holder.get(e, -1) if e >= 0 else -1
                reg = int(region[e]) if e >= 0 else -1
                if kind == "od":
                    out[r, x, y] = ident / max(max_blocks, 1)
                    out[2 + r, x, y] = hold / max(n_robots, 1)
                    out[4 + r, x, y] = reg / max(n_regions, 1)
                else:
                    out[6 + r, x, y] = (e == last) if last >= 0 else (0 <= e < g)
                    out[8 + r, x, y] = 0 <= e < g
                    out[10 + r, x, y] = hold / max(n_robots, 1)
                    out[12 + r, x, y] = reg / max(n_regions, 1)
                if obstacles:
                    out[channels - 2 + r, x, y] = e == -2
    if kind == "oi":
        for el in s.elements:
            for x, y, r, side in el.sides.tolist():
                out[3 * r + side, x, y] = 1.0
    return out.astype(np.float32)


@pytest.mark.parametrize("layout", [None, Obstacles(MultiGap(20, 15), count=6)], ids=["random gap", "obstacles"])
def test_grid_encoders_match_a_cell_by_cell_reference(layout: Obstacles | None) -> None:
    cfg = de.make_config("exp5.1", mode="any", remove_colliding=True, max_blocks=12)
    if layout is not None:
        cfg = cfg.with_(layout=layout)
    env = de.AssemblyEnv(cfg)
    n_regions = env.action_set.n_regions
    obstacles = layout is not None
    od = OrderDependentGrid(12, 2, n_regions, obstacles)
    oi = OrderIndependentGrid(2, n_regions, obstacles)
    rng = np.random.default_rng(5)
    obs, _ = env.reset(seed=6)
    for _ in range(40):
        st = env.state
        assert isinstance(st, BuildState)
        for enc, kind in ((od, "od"), (oi, "oi")):
            got = enc(st)
            ref = reference_grid(st.structure, kind, 12, 2, n_regions, obstacles)
            assert got.dtype == np.float32 and got.shape == enc.shape(cfg.layout.width, cfg.layout.height)
            assert np.array_equal(got, ref), kind
        assert np.array_equal(obs["observation"], oi(st))
        obs, _, term, trunc, _ = env.step(int(rng.choice(env.legal_actions())))
        if term or trunc:
            obs, _ = env.reset()


# ---------------------------------------------------------------- upstream checkers with the sparse form on
def test_checkers_pass_with_the_sparse_form_on() -> None:
    from pettingzoo.test import parallel_api_test

    check_env(de.AssemblyEnv(de.make_config("exp5.2", legal_actions_info=True)), skip_render_check=True)
    parallel_api_test(de.parallel_env("exp5.2", legal_actions_info=True), num_cycles=20)
