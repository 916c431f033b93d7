"""Environments: upstream checkers, twin rollouts, known-solution replays, masks, rewards, graph."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drystone.envs as de
from drystone.game.actions import Decoded
from drystone.sim import PlacementStatus
from drystone.tasks.layouts import KNOWN_RECIPES, FixedLayout, MultiGap, Obstacles, RandomGap, RandomTargets

IDS = list(de.IDS)


def make(env_id: str, **kw):
    return gym.make(env_id, **kw).unwrapped


def recipe_action(env, name: str, k: int, j: int, i: int) -> int:
    st = env.state
    s = st.structure
    sup = st.last_element
    d = Decoded(st.robot, False, sup, env.action_set.support_type(s, sup), env.config.blocks.index(name), j, i, k)
    return env.action_set.encode(s, d)


def play(env, actions):
    out = []
    for a in actions:
        assert env._mask[a] == 1, "every scripted action must be in the mask"
        out.append(env.step(a))
    return out


# ---------------------------------------------------------------- upstream checkers
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    check_env(make(env_id), skip_render_check=True)


@pytest.mark.parametrize("setup", ["quick", "exp5.2", "exp5.1"])
def test_pettingzoo_checkers(setup):
    from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

    parallel_api_test(de.parallel_env(setup), num_cycles=20)
    api_test(de.aec_env(setup), num_cycles=20)
    seed_test(lambda: de.aec_env(setup), num_cycles=10)
    parallel_seed_test(lambda: de.parallel_env(setup), num_cycles=10)


def test_action_set_sizes_of_the_thesis():
    assert make("drystone/Exp51-v0").action_set.n == 25_920
    assert make("drystone/Exp53-v0").action_set.n == 64_512
    assert make("drystone/Exp52-v0").action_set.n == 7_140
    assert de.parallel_env("exp5.2").action_set.n == 7_140


# ---------------------------------------------------------------- determinism
@pytest.mark.parametrize("env_id", ["drystone/Exp53-v0", "drystone/Exp52-v0"])
def test_same_seed_twin_rollouts_are_identical(env_id):
    a, b = make(env_id), make(env_id)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    for episode in range(3):
        oa, _ = a.reset(seed=100 + episode)
        ob, _ = b.reset(seed=100 + episode)
        for _ in range(40):
            assert np.array_equal(oa["observation"], ob["observation"])
            assert np.array_equal(oa["action_mask"], ob["action_mask"])
            act_a = int(rng_a.choice(np.flatnonzero(oa["action_mask"])))
            act_b = int(rng_b.choice(np.flatnonzero(ob["action_mask"])))
            assert act_a == act_b
            oa, ra, ta, tra, ia = a.step(act_a)
            ob, rb, tb, trb, ib = b.step(act_b)
            assert (ra, ta, tra, ia["event"]) == (rb, tb, trb, ib["event"])
            if ta or tra:
                break


# ---------------------------------------------------------------- known solutions
@pytest.mark.parametrize("gap", sorted(KNOWN_RECIPES))
def test_known_constructions_succeed(gap):
    env = make("drystone/Exp51-v0")
    env.reset(seed=0, options={"gap": gap})
    results = []
    for step in KNOWN_RECIPES[gap]:
        a = recipe_action(env, *step)
        results += play(env, [a])
    *middle, last = results
    assert all(not r[2] for r in middle)
    assert last[2] and last[4]["event"] == "success" and last[4]["success"]
    assert env.state.structure.holds == (-1, -1)
    assert not last[0]["action_mask"].any(), "terminal states carry an all-zero mask"


def test_hexagons_alone_bridge_gaps_1_and_2():
    assert all(step[0] == "hexagon" for g in (1, 2) for step in KNOWN_RECIPES[g])


def test_three_hexagon_arch_across_gap_3_connects_but_needs_its_robot():
    # thesis facts §4.10: the arch touches the far ground at a vertex but cannot stand alone, so
    # the robots keep holding and the episode goes on
    env = make("drystone/Exp51-v0")
    env.reset(seed=0, options={"gap": 3})
    for step in (("hexagon", 0, 0, 0), ("hexagon", 5, 0, 0), ("hexagon", 1, 0, 0)):
        _, reward, terminated, truncated, info = play(env, [recipe_action(env, *step)])[0]
    assert env.state.structure.connected and not terminated and not truncated
    assert info["event"] == "placed" and env.state.structure.holds == (2, 1)


def test_cantilever_fails_where_the_statics_say():
    env = make("drystone/Exp51-v0")
    env.reset(seed=0, options={"gap": 10})
    events = []
    a = recipe_action(env, "hexagon", 0, 0, 0)
    for _ in range(10):
        _, reward, terminated, _, info = play(env, [a])[0]
        events.append(info["event"])
        if terminated:
            break
        a = recipe_action(env, "hexagon", 5, 0, 0)  # up and to the left, against the held block
    # a diagonal chain stands with its newest block held up to 4 blocks; releasing block 4 while
    # block 5 is held makes it fall: the 6th action fails (mirror of facts §4.10's k = 4 chain)
    assert events == ["placed"] * 5 + ["unstable_release"]
    assert reward == -2.0


def test_rewards_decomposed_by_hand():
    env = make("drystone/Exp51-v0")
    env.reset(seed=0, options={"gap": 1})
    rewards = [r for _, r, *_ in play(env, [recipe_action(env, "hexagon", 0, 0, 0)])]
    rewards += [r for _, r, *_ in play(env, [recipe_action(env, "hexagon", 5, 0, 0)])]
    rewards += [r for _, r, *_ in play(env, [recipe_action(env, "hexagon", 1, 0, 0)])]
    # place −0.2 + one contact side 0.05 (not closer: facts §3) ; same ; place + success 5 + closer 0.4
    # + two contact sides (the previous hexagon and the wide ground)
    assert rewards == pytest.approx([-0.15, -0.15, -0.2 + 5 + 0.4 + 0.1])
    env.reset(seed=0, options={"gap": 3})
    _, r, *_ = env.step(recipe_action(env, "linkh", 0, 0, 1))
    assert r == pytest.approx(-0.2 + 0.4 + 0.05)  # closer


def test_illegal_action_ends_the_episode_without_raising():
    env = make("drystone/Exp53-v0")
    obs, _ = env.reset(seed=3)
    bad = int(np.flatnonzero(obs["action_mask"] == 0)[0])
    _, reward, terminated, truncated, info = env.step(bad)
    assert terminated and not truncated and reward == -2.0 and info["event"] == "illegal"
    env.reset(seed=3)
    _, reward, terminated, *_ = env.step(10**9)
    assert terminated and reward == -2.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_step_limit_truncates_or_fails():
    recipe = KNOWN_RECIPES[4]
    for as_failure in (False, True):
        env = de.AssemblyEnv(de.make_config("exp5.1", max_blocks=2, timeout_is_failure=as_failure))
        env.reset(seed=0, options={"gap": 4})
        play(env, [recipe_action(env, *recipe[0])])
        _, reward, terminated, truncated, info = play(env, [recipe_action(env, *recipe[1])])[0]
        if as_failure:
            assert terminated and not truncated and reward == -2.0 and info["event"] == "timeout"
        else:
            assert truncated and not terminated and reward == pytest.approx(0.3)
            assert info["action_mask"].any(), "a truncated state is not terminal: its mask is real"


def test_masks_only_open_the_acting_robots_half():
    env = make("drystone/Exp53-v0")
    obs, info = env.reset(seed=0)
    n = env.action_set.n // 2
    assert obs["action_mask"][:n].any() and not obs["action_mask"][n:].any()
    env.step(recipe_action(env, "hexagon", 0, 0, 0))  # on top of the triangle
    assert not env._mask[:n].any() and env._mask[n:].any()
    assert np.array_equal(env.action_masks(), env._mask.astype(bool))


def test_last_block_mask_counts_of_the_thesis():
    env = make("drystone/Exp51-v0")
    obs, _ = env.reset(seed=0, options={"gap": 5})
    assert obs["action_mask"].sum() == 15  # support triangle
    play(env, [recipe_action(env, "hexagon", 0, 0, 0)])
    assert env._mask.sum() == 30  # support hexagon


@pytest.mark.parametrize("env_id", ["drystone/Exp52-v0", "drystone/Exp53-v0"])
def test_with_collision_removal_no_masked_in_action_collides(env_id):
    env = make(env_id)
    if not env.config.remove_colliding:
        env = de.AssemblyEnv(env.config.with_(remove_colliding=True))
    rng = np.random.default_rng(1)
    checked = 0
    for ep in range(4):
        obs, _ = env.reset(seed=ep)
        for _ in range(15):
            s = env.state.structure
            for a in np.flatnonzero(obs["action_mask"]).tolist():
                d = env.action_set.decode(s, a, env.state.task.start_ground)
                shape = env.action_set.block_shapes[d.shape]
                off = s.relative_offset(d.support, d.support_side, shape, d.new_side, d.k)
                cells = shape.cells + np.array([off[0], off[1], 0])
                assert s.check_cells(cells) is PlacementStatus.OK
                checked += 1
            obs, _, term, trunc, info = env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
            assert info["event"] not in ("collision", "out_of_bounds")
            if term or trunc:
                break
    assert checked > 100


# ---------------------------------------------------------------- decentralized game
def test_simultaneous_dynamic_collision_and_stay():
    env = de.parallel_env("exp5.2")
    obs, _ = env.reset(seed=0, options={"gap": 3})
    stay = env.action_set.stay_index
    _, rewards, terms, _, infos = env.step({"robot_0": stay, "robot_1": stay})
    assert rewards == {"robot_0": pytest.approx(-0.3), "robot_1": pytest.approx(-0.3)}
    assert not any(terms.values())
    same = int([a for a in np.flatnonzero(obs["robot_0"]["action_mask"]) if a != stay][0])
    assert obs["robot_1"]["action_mask"][same]  # both robots may choose it ...
    _, rewards, terms, _, infos = env.step({"robot_0": same, "robot_1": same})
    assert infos["robot_0"]["event"] == "placed" and infos["robot_1"]["event"] == "collision"
    assert all(terms.values()) and env.agents == []
    # individual rewards keep each robot's own outcome
    env = de.parallel_env("exp5.2", aggregation="individual")
    env.reset(seed=0, options={"gap": 3})
    _, rewards, *_ = env.step({"robot_0": same, "robot_1": same})
    assert rewards["robot_1"] == -2.0 and rewards["robot_0"] > -2.0


def test_simultaneous_success_needs_every_robot_valid():
    # gap 1 on exp 5.2 (centred wide grounds): robots build and the success test looks at everyone
    env = de.parallel_env("exp5.2")
    rng = np.random.default_rng(0)
    successes = 0
    for ep in range(30):
        obs, _ = env.reset(seed=ep, options={"gap": 1})
        while env.agents:
            acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
            obs, rewards, terms, truncs, infos = env.step(acts)
            if infos["robot_0"]["success"]:
                successes += 1
                assert all(i["event"] == "success" for i in infos.values())
                assert env.state.structure.connected and env.state.structure.holds == (-1, -1)
    assert successes > 0


# ---------------------------------------------------------------- encoders
def test_grid_encoders_channels():
    from drystone.encoders import OrderDependentGrid, OrderIndependentGrid

    env = make("drystone/Exp51-v0")
    env.reset(seed=0, options={"gap": 3})
    play(env, [recipe_action(env, "linkh", 0, 0, 1)])
    st = env.state
    od = OrderDependentGrid(30, 2, 2)(st)
    oi = OrderIndependentGrid(2, 2)(st)
    assert od.shape == (6, 21, 16) and oi.shape == (14, 21, 16)
    blk = st.structure.block(0)
    x, y, r = (int(v) for v in blk.cells[0])
    assert od[r, x, y] == pytest.approx(1 / 30)  # block id 1
    assert od[2 + r, x, y] == pytest.approx(0.0)  # held by robot 0
    assert od[4 + r, x, y] == pytest.approx(1 / 2)  # region 1
    assert od[0, 0, 0] == -1 / 30 and od[1, 0, 0] == 0.0  # (0,0,1) is wide ground, (0,0,0) empty
    assert oi[6 + r, x, y] == 1.0 and oi[8 + 1, 0, 0] == 1.0
    # outer-side flags: every outer side of the block is flagged at its own cell; the linkh's two
    # interior cells own no outer side of orientation facing inwards
    sides = blk.sides
    assert all(oi[3 * sr + ss, sx, sy] == 1.0 for sx, sy, sr, ss in sides.tolist())
    inner = {(int(c[0]), int(c[1]), int(c[2])) for c in blk.cells}
    own_flags = sum(oi[3 * r_ + s_, x_, y_] for x_, y_, r_ in inner for s_ in range(3))
    assert own_flags == len(sides)  # 6 cells × 3 sides − 2 × 5 shared = 8 outer sides
    assert (od[0:2, 20, :] == -1 / 30).all()  # the guard column is empty


def test_graph_action_nodes_are_the_feasible_actions():
    pytest.importorskip("torch_geometric")
    from drystone.encoders.graph import GraphEncoder

    for env_id in ("drystone/Exp51-v0", "drystone/Exp52-v0"):
        env = make(env_id)
        enc = GraphEncoder(env.action_set)
        rng = np.random.default_rng(2)
        obs, _ = env.reset(seed=4)
        for _ in range(6):
            g = enc(env.state, obs["action_mask"])
            legal = np.flatnonzero(obs["action_mask"])
            assert g["new_block"].x.shape[0] == len(legal)
            assert g.action_index.tolist() == legal.tolist()
            dst = g["side_sup", "describes", "new_block"].edge_index[1].tolist()
            assert sorted(dst) == list(range(len(legal)))  # each action node hangs on one support side
            s = env.state.structure
            for q, a in enumerate(legal.tolist()):
                d = env.action_set.decode(s, a, env.state.task.start_ground)
                assert g["new_block"].x[q, d.shape] == 1.0 and g["new_block"].x[q, -1] == d.new_side
            assert g["robot", "chooses", "new_block"].edge_index.shape[1] == len(legal)
            assert g["robot", "holds", "block"].edge_index.shape[1] == sum(h >= 0 for h in s.holds)
            obs, _, term, trunc, _ = env.step(int(rng.choice(legal)))
            if term or trunc:
                break


# ---------------------------------------------------------------- layouts
def test_layouts_sample_valid_tasks():
    rng = np.random.default_rng(0)
    for layout in (RandomGap(), MultiGap(), RandomTargets(n_targets=3), Obstacles(RandomGap(), count=5)):
        task = layout.sample(rng)
        assert task.structure.n_blocks == 0 and not task.structure.connected
    t = Obstacles(RandomGap(), count=5).sample(rng)
    assert len(t.structure.obstacles) == 5
    fixed = FixedLayout.from_file("examples/arch-links-gap3.json")
    assert fixed.sample(rng).structure.n_grounds == 2 and fixed.sample(rng).start_ground == 1
    env = de.AssemblyEnv(de.make_config("exp5.1", layout=Obstacles(RandomGap(), count=4)))
    obs, _ = env.reset(seed=1)
    assert obs["observation"].shape[0] == 16  # OI + two obstacle channels
    assert obs["observation"][14:].sum() == 4
    env3 = de.AssemblyEnv(de.make_config("exp5.1", layout=MultiGap(20, 15), mode="any", max_blocks=10))
    obs, _ = env3.reset(seed=0)
    assert env3.state.structure.n_grounds == 3 and obs["action_mask"].any()


def test_unknown_block_name_is_a_clear_error():
    with pytest.raises(Exception, match="unknown shape"):
        de.make_config("exp5.1", blocks=("pentagon",))
    with pytest.raises(KeyError, match="known"):
        de.make_config("exp9")


def test_render_mode_rgb_array():
    env = gym.make("drystone/Quick-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0
    check_env(env.unwrapped)
    penv = de.parallel_env("quick", render_mode="rgb_array")
    penv.reset(seed=0)
    assert penv.render().shape == frame.shape


def test_an_illegal_action_beside_a_legal_placement_does_not_raise():
    env = de.parallel_env("exp5.2", aggregation="individual")
    obs, _ = env.reset(seed=0, options={"gap": 3})
    stay = env.action_set.stay_index
    legal = next(int(a) for a in np.flatnonzero(obs["robot_1"]["action_mask"]) if a != stay)
    bad = int(np.flatnonzero(obs["robot_0"]["action_mask"] == 0)[0])
    _, rewards, terms, _, infos = env.step({"robot_0": bad, "robot_1": legal})
    assert infos["robot_0"]["event"] == "illegal" and infos["robot_1"]["event"] == "not_placed"
    assert rewards["robot_0"] == -2.0 and rewards["robot_1"] == pytest.approx(-0.2)
    assert all(terms.values()) and env.state.structure.n_blocks == 0


def test_od_observations_stay_in_their_space_in_the_parallel_game():
    env = de.parallel_env("exp5.2", encoder="od", max_blocks=3)
    rng = np.random.default_rng(1)
    for ep in range(5):
        obs, _ = env.reset(seed=ep)
        while env.agents:
            for a in env.agents:
                assert env.observation_space(a).contains(obs[a])
            stay = env.action_set.stay_index
            acts = {a: int(rng.choice([x for x in np.flatnonzero(obs[a]["action_mask"]) if x != stay] or [stay]))
                    for a in env.agents}
            obs, *_ = env.step(acts)
        for a in env.possible_agents:
            assert env.observation_space(a).contains(obs[a])


def test_gap_outside_the_layout_is_a_clear_error():
    env = make("drystone/Exp52-v0")
    with pytest.raises(ValueError, match="outside this layout's range 1..7"):
        env.reset(options={"gap": 9})
    with pytest.raises(ValueError, match="no gaps"):
        de.parallel_env("exp5.2", layout=RandomTargets(15, 15)).reset(options={"gap": 2})


@pytest.mark.parametrize("env_id", ["drystone/Quick-v0", "drystone/Exp53-v0"])
def test_vector_envs_sync_and_async_agree(env_id: str) -> None:
    """``gymnasium.make_vec`` over drystone ids works in both modes and gives the same rollouts for the
    same seeds (Gymnasium's next-step autoreset: the step after a terminal one resets; a terminal state's
    mask is all zeros, so any action is taken there)."""
    import gymnasium as gym

    def rollout(mode: str) -> list[tuple[float, ...]]:
        env = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(25):
            acts = [int(rng.choice(np.flatnonzero(m))) if m.any() else 0 for m in obs["action_mask"]]
            obs, r, term, trunc, _ = env.step(np.array(acts))
            out.append((*map(float, r), *map(float, term)))
        env.close()
        return out

    sync = rollout("sync")
    assert sync == rollout("async")
    assert any(t for row in sync for t in row[2:])  # some episode ended (and was reset)
