"""Named training configurations: the thesis's tables, and CPU-sized versions of each.

The thesis presets reproduce the appendix tables (setup: tables 1–3; agents: tables 4–7; rewards:
table 8, the environment default) and are meant for a GPU (batch 512, 64 channels).  Each ``-cpu``
preset keeps the task (grid, blocks, gaps, rewards, algorithm, encoder, γ, τ, target entropy, α
settings, lower bound) and shrinks the networks, the batch and the budget so that it runs in about 30
minutes on the project's 2-core machine; its docstring states what it cost there.

Where the tables are silent the thesis code's values are used (facts §8.8–8.9): the exp-5.3 replay
buffer of 30 000 transitions.  ``PRESETS[name]()`` returns a fresh :class:`TrainConfig`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from drystone.agents.config import LearnerConfig, NetworkConfig
from drystone.train.config import ConfigError, TrainConfig

PRESETS: dict[str, Callable[[], TrainConfig]] = {}
"""Preset name → function returning its configuration (the function's docstring describes it)."""


def _preset(name: str) -> Callable[[Callable[[], TrainConfig]], Callable[[], TrainConfig]]:
    def register(fn: Callable[[], TrainConfig]) -> Callable[[], TrainConfig]:
        def make() -> TrainConfig:
            return replace(fn(), preset=name)

        make.__doc__ = fn.__doc__
        make.__name__ = fn.__name__
        PRESETS[name] = make
        return make

    return register


def get_preset(name: str) -> TrainConfig:
    """The configuration of preset ``name``.

    Raises:
        ConfigError: unknown name (the message lists the known ones).
    """
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    return PRESETS[name]()


def describe(name: str) -> str:
    """The first paragraph of a preset's docstring, on one line."""
    doc = (PRESETS[name].__doc__ or "").strip()
    return " ".join(doc.split("\n\n")[0].split())


# Table 4 (both CNN agents, exp 5.1) = Table 6 (OD agents, exp 5.2)
TABLE4_NET = NetworkConfig(channels=64, conv_layers=4, fc_layers=3, fc_width=64, dueling=True)
TABLE4 = LearnerConfig(gamma=0.9, batch_size=512, lr=1e-4, target_entropy=1.8, tau=5e-4, weight_decay=1e-4,
                       init_alpha=1.0, lr_alpha=1e-3, lower_bound_v=-2.0)
# Table 5 (GNN agent, exp 5.1)
TABLE5_NET = NetworkConfig(gnn_layers=5, gnn_hidden=64)
TABLE5 = replace(TABLE4, init_alpha=0.01, lr_alpha=1e-4)
# Table 7 (both OI agents, exp 5.3)
TABLE7_NET = NetworkConfig(channels=64, conv_layers=6, fc_layers=3, fc_width=128, dueling=True)
TABLE7 = replace(TABLE4, batch_size=256, epsilon=0.03)

# ------------------------------------------------------------------------------ a tutorial task


@_preset("quick-sac")
def quick_sac() -> TrainConfig:
    """The ``quick`` task (hexagons, gaps 1–2, 10×8) with a small SAC: greedy success on both gaps within
    500 episodes on 10 of 10 seeds (~1 min each on 2 CPU cores; tests/test_train.py's slow test).

    Target entropy 0.5 nats instead of the thesis's 1.8: with one block type the states of this task
    have few legal actions, and 1.8 nats keeps the policy near uniform over them, so the greedy policy
    flips from one evaluation to the next (greedy success 1.0 on 2 of 4 seeds at episode 500 with 1.8,
    10 of 10 with 0.5; docs/results.md, "Quick tasks").
    """
    return TrainConfig(setup="quick", encoder="oi", algo="sac", episodes=600, buffer_size=5_000, eval_every=50,
                       eval_episodes=5, log_every=50, checkpoint_every=100,
                       net=NetworkConfig(channels=16, conv_layers=1, fc_layers=2, fc_width=64),
                       learner=LearnerConfig(batch_size=64, lr=1e-3, tau=0.01, target_entropy=0.5))


@_preset("quick-a2c")
def quick_a2c() -> TrainConfig:
    """The ``quick`` task with a small A2C (ε-greedy 0.03), same networks as ``quick-sac``."""
    return replace(quick_sac(), algo="a2c")


# ------------------------------------------------------------------------------ thesis presets


@_preset("exp5.1-od")
def exp51_od() -> TrainConfig:
    """Exp 5.1, order-dependent grid, SAC (tables 1, 4): 10 000 episodes, buffer 5 000. GPU scale."""
    return TrainConfig(setup="exp5.1", encoder="od", algo="sac", episodes=10_000, buffer_size=5_000,
                       eval_every=500, checkpoint_every=1_000, net=TABLE4_NET, learner=TABLE4)


@_preset("exp5.1-oi")
def exp51_oi() -> TrainConfig:
    """Exp 5.1, order-independent grid, SAC (tables 1, 4): 10 000 episodes, buffer 5 000. GPU scale."""
    return replace(exp51_od(), encoder="oi")


@_preset("exp5.1-gnn")
def exp51_gnn() -> TrainConfig:
    """Exp 5.1, heterogeneous graph and GNN, SAC (tables 1, 5): 10 000 episodes, buffer 5 000. GPU scale."""
    return replace(exp51_od(), encoder="graph", net=TABLE5_NET, learner=TABLE5)


@_preset("exp5.2-central")
def exp52_central() -> TrainConfig:
    """Exp 5.2, one supervisor, OD grid, SAC (tables 2, 6): 40 000 episodes, buffer 500. GPU scale."""
    return TrainConfig(setup="exp5.2", encoder="od", algo="sac", training="central", episodes=40_000,
                       buffer_size=500, eval_every=2_000, checkpoint_every=2_000, net=TABLE4_NET, learner=TABLE4)


@_preset("exp5.2-decentral")
def exp52_decentral() -> TrainConfig:
    """Exp 5.2, two independent SAC agents, shared reward, OD grid (tables 2, 6): 40 000 episodes. GPU scale."""
    return replace(exp52_central(), training="decentral", reward_sharing="shared")


@_preset("exp5.3-sac")
def exp53_sac() -> TrainConfig:
    """Exp 5.3, OI grid, SAC (tables 3, 7): 70 000 episodes, buffer 30 000 (code). GPU scale."""
    return TrainConfig(setup="exp5.3", encoder="oi", algo="sac", episodes=70_000, buffer_size=30_000,
                       buffer_mib=2048.0, eval_every=2_000, checkpoint_every=2_000, net=TABLE7_NET, learner=TABLE7)


@_preset("exp5.3-a2c")
def exp53_a2c() -> TrainConfig:
    """Exp 5.3, OI grid, A2C with ε-greedy ε = 0.03 (tables 3, 7): 100 000 episodes. GPU scale."""
    return replace(exp53_sac(), algo="a2c", episodes=100_000)


# ------------------------------------------------------------------------------ CPU presets
# Sized on the project's 2-core machine (see each docstring and docs/performance.md, "Learning").

CPU_NET = NetworkConfig(channels=16, conv_layers=2, fc_layers=2, fc_width=64, dueling=True)
CPU_GNN = NetworkConfig(gnn_layers=3, gnn_hidden=32, gnn_in_channels=16, gnn_bases=5)


def _cpu(cfg: TrainConfig, **changes: object) -> TrainConfig:
    base: dict[str, object] = {"net": CPU_NET, "learner": replace(cfg.learner, batch_size=64), "eval_every": 250,
                               "eval_episodes": 5, "checkpoint_every": 250}
    base.update(changes)
    return replace(cfg, **base)  # type: ignore[arg-type]


@_preset("exp5.1-od-cpu")
def exp51_od_cpu() -> TrainConfig:
    """Exp 5.1 OD SAC for 2 CPU cores (about 30 min): 16 channels, 2+1 convs, 2×64 FC, batch 64, 20 000 steps.

    Cost measured on the project's 2-core machine: 11.6 steps/s with their updates
    (``benchmarks/bench_train.py``, 400 steps, evaluation excluded) → about 29 min; a 1-minute
    ``drystone train`` run (evaluation and checkpoints included) did 730 steps in 59.4 s → about
    27 min.
    """
    return _cpu(exp51_od(), episodes=10_000, total_steps=20_000)


@_preset("exp5.1-oi-cpu")
def exp51_oi_cpu() -> TrainConfig:
    """Exp 5.1 OI SAC for 2 CPU cores (about 30 min): 16 channels, 2+1 convs, 2×64 FC, batch 64, 20 000 steps.

    Cost measured on the project's 2-core machine: 11.8 steps/s with their updates
    (``benchmarks/bench_train.py``, 400 steps, evaluation excluded) → about 28 min; a 1-minute
    ``drystone train`` run (evaluation and checkpoints included) did 731 steps in 59.6 s → about
    27 min.
    """
    return _cpu(exp51_oi(), episodes=10_000, total_steps=20_000)


@_preset("exp5.1-gnn-cpu")
def exp51_gnn_cpu() -> TrainConfig:
    """Exp 5.1 GNN SAC for 2 CPU cores (about 30 min): 3 gated convolutions × 32, batch 32, 11 000 steps.

    Cost measured on the project's 2-core machine: 6.0 steps/s with their updates
    (``benchmarks/bench_train.py``, 400 steps, evaluation excluded) → about 31 min; a 1-minute
    ``drystone train`` run (evaluation and checkpoints included) did 385 steps in 59.4 s → about
    28 min.
    """
    cfg = exp51_gnn()
    return _cpu(cfg, net=CPU_GNN, learner=replace(cfg.learner, batch_size=32), episodes=10_000, total_steps=11_000)


@_preset("exp5.2-central-cpu")
def exp52_central_cpu() -> TrainConfig:
    """Exp 5.2 supervisor OD SAC for 2 CPU cores (about 30 min): 16 channels, 2+1 convs, batch 64, 32 000 steps.

    Cost measured on the project's 2-core machine: 18.8 steps/s with their updates
    (``benchmarks/bench_train.py``, 400 steps, evaluation excluded) → about 28 min; a 1-minute
    ``drystone train`` run (evaluation and checkpoints included) did 1203 steps in 59.7 s → about
    26 min.
    """
    return _cpu(exp52_central(), episodes=40_000, total_steps=32_000)


@_preset("exp5.2-decentral-cpu")
def exp52_decentral_cpu() -> TrainConfig:
    """Exp 5.2 two OD SAC agents for 2 CPU cores (about 30 min): 16 channels, 2+1 convs, batch 64, 16 000 rounds.

    Cost measured on the project's 2-core machine: 9.6 rounds/s with their updates
    (``benchmarks/bench_train.py``, 400 rounds, evaluation excluded) → about 28 min; a 1-minute
    ``drystone train`` run (evaluation and checkpoints included) did 486 rounds in 59.5 s → about
    33 min.
    """
    return _cpu(exp52_decentral(), episodes=40_000, total_steps=16_000)


@_preset("exp5.3-sac-cpu")
def exp53_sac_cpu() -> TrainConfig:
    """Exp 5.3 OI SAC for 2 CPU cores (about 30 min): 16 channels, 3+1 convs, 2×64 FC, batch 64, 10 000 steps.

    Cost measured on the project's 2-core machine: 5.7 steps/s with their updates
    (``benchmarks/bench_train.py``, 400 steps, evaluation excluded) → about 29 min; a 1-minute
    ``drystone train`` run (evaluation and checkpoints included) did 386 steps in 60.1 s → about
    26 min.
    """
    return _cpu(exp53_sac(), net=replace(CPU_NET, conv_layers=3), episodes=70_000, total_steps=10_000,
                buffer_size=10_000, buffer_mib=1024.0)


@_preset("exp5.3-sac-demos")
def exp53_sac_demos() -> TrainConfig:
    """Exp 5.3 SAC from the planner's demonstrations (issue 12): ``exp5.3-sac-cpu`` with every gap's
    plan cloned into the actor and kept in the replay buffer (``demos=both``), half of every batch drawn
    from the demonstrations (``demo_share=0.5``, symmetric sampling), the critics fitted for 500 updates
    before the actor moves, a cloning term of weight 20 after every update and a target entropy of 0.5;
    1 500 environment steps. Each gap is planned with at most 15 000 LP solves (``demo_lp``; about 10 s
    on one idle core of the 2-core machine), so the demonstrations do not depend on its load. Measured
    on the 2-core machine (3 seeds, docs/results.md): 7.5–8.5 min per seed beside another run, planning
    included; no gap bucket of the greedy policy ends below the clone's, and every seed's greedy policy
    bridges all 19 gaps (gaps 11–19: 78/89/89 % → 100 %)."""
    return replace(exp53_sac_cpu(), total_steps=1500, eval_every=0, demos="both", demo_share=0.5, demo_lp=15000,
                   critic_warmup=500, bc_weight=20.0, learner=replace(exp53_sac_cpu().learner, target_entropy=0.5))


@_preset("exp5.3-a2c-cpu")
def exp53_a2c_cpu() -> TrainConfig:
    """Exp 5.3 OI A2C for 2 CPU cores (about 30 min): 16 channels, 3+1 convs, 2×64 FC, batch 64, 24 000 steps.

    Cost measured on the project's 2-core machine: 13.8 steps/s with their updates
    (``benchmarks/bench_train.py``, 400 steps, evaluation excluded) → about 29 min; a 1-minute
    ``drystone train`` run (evaluation and checkpoints included) did 854 steps in 59.6 s → about
    28 min.

    More steps than the SAC preset: the thesis gave A2C the same training time (its updates cost
    about half as much here); for the same number of updates use ``--set total_steps=10000``.
    """
    return replace(exp53_sac_cpu(), algo="a2c", episodes=100_000, total_steps=24_000)


# ------------------------------------------------------------------------------ expert iteration
# The apprentice's networks are the -cpu presets' actor (and an A2C-like value network); the labels come
# from the planner (drystone.train.exit).  Budgets are stated in each docstring.

EXIT_LEARNER = LearnerConfig(batch_size=64, lr=1e-3, weight_decay=1e-5, max_grad_norm=5.0)


@_preset("quick-exit")
def quick_exit() -> TrainConfig:
    """The ``quick`` task with expert iteration: 8 iterations of 8 sampled episodes, each visited state
    labelled by the planner (at most 1 500 LP solves, about 1 s on one core of the 2-core machine), 100
    gradient steps per iteration (well under a minute on 2 CPU cores)."""
    return replace(quick_sac(), algo="exit", episodes=64, eval_every=16, checkpoint_every=32,
                   exit_rollouts=8, exit_updates=100, exit_label_budget=1.0, exit_label_lp=1500,
                   learner=EXIT_LEARNER)


def _exit(base: TrainConfig, episodes: int) -> TrainConfig:
    """A -cpu preset's task and actor (no dueling head: expert iteration has no critic) trained by expert
    iteration: 16 sampled episodes per iteration, 300 gradient steps, at most 7 500 LP solves of planner
    per new state and 180 000 for the empty task of each gap (about 5 s and 120 s on one idle core of
    the 2-core machine). The budgets are LP solves, not seconds, so that a run's labels — and with them
    its course — do not depend on the machine's speed or load (``exit_label_lp``)."""
    return replace(base, algo="exit", episodes=episodes, total_steps=None, eval_every=episodes // 3, eval_episodes=5,
                   checkpoint_every=episodes // 3, exit_rollouts=16, exit_updates=300, exit_label_budget=5.0,
                   exit_seed_budget=120.0, exit_label_lp=7500, exit_seed_lp=180000, learner=EXIT_LEARNER,
                   net=replace(base.net, dueling=False))


@_preset("exp5.3-exit")
def exp53_exit() -> TrainConfig:
    """Exp 5.3 (30 × 20, μ 0.7, gaps 1–19) with expert iteration on 2 CPU cores: the -cpu actor (16
    channels, 3+1 convs, 2×64 FC); 384 episodes (24 iterations; 12–19 min per seed on the 2-core
    machine with one or two other runs beside it, planning included; docs/results.md)."""
    return _exit(exp53_sac_cpu(), 384)


@_preset("exp5.1-exit")
def exp51_exit() -> TrainConfig:
    """Exp 5.1 (20 × 15, μ 0.5, gaps 1–10) with expert iteration on 2 CPU cores: the -cpu actor (16
    channels, 2+1 convs, 2×64 FC); 192 episodes (12 iterations)."""
    return _exit(exp51_oi_cpu(), 192)


@_preset("exp5.2-exit")
def exp52_exit() -> TrainConfig:
    """Exp 5.2 (15 × 15, hexagons, any support, collision removal) with expert iteration on 2 CPU cores:
    the -cpu actor over the "any support" action set; 192 episodes (12 iterations)."""
    return _exit(exp52_central_cpu(), 192)


@_preset("exp5.2-exit-decentral")
def exp52_exit_decentral() -> TrainConfig:
    """Exp 5.2 decentralized (the PettingZoo game: two robots act at the same time, each on its own
    observation and mask) with expert iteration: one -cpu actor per robot, trained on the planner's
    joint plans (the robot whose turn it is places, the other stays; centralized training,
    decentralized execution); 192 episodes (12 iterations)."""
    return _exit(exp52_decentral_cpu(), 192)


__all__ = ["PRESETS", "describe", "get_preset"]
