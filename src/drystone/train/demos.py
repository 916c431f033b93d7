"""Planner demonstrations for a training run (issue 6; ``demos``, ``bc_updates``, ``bc_weight``).

Before training, :func:`plan_demonstrations` plans every gap of ``demo_gaps`` (default: the task's
range) for ``demo_seeds`` seeds with :func:`drystone.plan.demos.demonstrations`, replays the plans in the
run's environment and turns each step into a learner observation and action (one ``demos.csv`` row per
gap and seed).  ``demos=buffer``/``both`` puts the transitions in the replay buffer; ``demos=bc``/``both``
clones them into the actor first (:func:`clone_demonstrations`, one ``pretrain.csv`` row); ``bc_weight``
keeps them for a cloning step after every update, and a checkpoint keeps them compact
(:func:`pack_demos`, :func:`unpack_demos`).  Only centralized grid learners take demonstrations.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from drystone.agents.codecs import GridCodec, GridObservation
from drystone.train.config import ConfigError, TrainConfig
from drystone.train.environments import env_config
from drystone.train.records import RunRecorder
from drystone.train.rollout import Transition

Demo = tuple[GridObservation, int]
"""One demonstrated step: the learner's observation and the planner's action as a learner action."""


def demo_gap_range(cfg: TrainConfig, gaps: Sequence[int]) -> tuple[int, int]:
    """The gaps ``(lo, hi)`` to plan: ``cfg.demo_gaps``, else the task's ``gaps``.

    Raises:
        ConfigError: neither is there.
    """
    if cfg.demo_gaps is not None:
        return cfg.demo_gaps
    if gaps:
        return min(gaps), max(gaps)
    raise ConfigError("demos need a layout with gaps (or demo_gaps=lo,hi)")


def plan_demonstrations(cfg: TrainConfig, gaps: Sequence[int], recorder: RunRecorder,
                        on_transition: Transition | None = None, on_gap: Callable[[int, int], None] | None = None,
                        should_stop: Callable[[], bool] | None = None) -> list[Demo] | None:
    """Plan the demonstrations of a run (module docstring); one ``demos.csv`` row per gap and seed.

    Args:
        cfg: the run's configuration (``demo_gaps``, ``demo_budget`` or ``demo_lp``, ``demo_seeds``).
        gaps: the task's gaps (used when ``cfg.demo_gaps`` is not set).
        recorder: the run's records.
        on_transition: sees every demonstrated transition as agent 0's (e.g. the replay buffer's
            ``add``), in planning order, once every gap is planned.
        on_gap: ``on_gap(done, total)`` after each planned gap and seed (progress).
        should_stop: polled before each gap; ``True`` abandons the planning (nothing is recorded or
            passed on).

    Returns:
        every demonstrated ``(observation, action)``, in planning order (seed-major, then gap), or
        ``None`` when stopped.

    Raises:
        ConfigError: no gaps to plan, or the planner found no demonstration at all within the budget.
    """
    from drystone.plan.demos import demonstrations

    lo, hi = demo_gap_range(cfg, gaps)
    ec = env_config(cfg)
    pairs: list[Demo] = []
    transitions: list[tuple[GridObservation, int, float, GridObservation, bool]] = []
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    total = cfg.demo_seeds * (hi - lo + 1)
    for s in range(cfg.demo_seeds):
        for gap in range(lo, hi + 1):
            if should_stop is not None and should_stop():
                return None
            n = 0
            for t in demonstrations(ec, [gap], budget=cfg.demo_budget, seed=s, lp_budget=cfg.demo_lp or None):
                o, o2 = GridObservation(t.obs, t.mask), GridObservation(t.next_obs, t.next_mask)
                a = GridCodec.position(t.mask, t.action)
                pairs.append((o, a))
                transitions.append((o, a, t.reward, o2, t.done))
                n += 1
            rows.append({"seed": s, "gap": gap, "transitions": n, "planned": n > 0,
                         "wall_s": round(time.perf_counter() - t0, 3)})
            if on_gap is not None:
                on_gap(len(rows), total)
    for row in rows:
        recorder.row("demos.csv", row)
    if on_transition is not None:
        for o, a, r, o2, done in transitions:
            on_transition(0, o, a, r, o2, done)
    if not pairs:
        key, within = ("demo_lp", f"{cfg.demo_lp} LP solves") if cfg.demo_lp else ("demo_budget", f"{cfg.demo_budget:g} s")
        raise ConfigError(f"the planner found no demonstration for gaps {lo}-{hi} within {key}={within}; "
                          f"raise {key} or set demos=none")
    return pairs


def clone_demonstrations(cfg: TrainConfig, learner: Any, codec: GridCodec, pairs: list[Demo],
                         recorder: RunRecorder, t0: float) -> None:
    """Behaviour-clone ``pairs`` into ``learner``'s actor (``cfg.bc_updates`` steps of
    ``cfg.learner.batch_size``, generator seeded from ``(cfg.seed, 0xBC)``) and write the outcome to
    ``pretrain.csv`` (``wall_s``: seconds since ``t0``, a ``time.perf_counter()`` value)."""
    from drystone.agents.bc import behaviour_clone

    rng = np.random.default_rng([cfg.seed, 0xBC])
    st = behaviour_clone(learner, codec, pairs, cfg.bc_updates, cfg.learner.batch_size, rng,
                         cfg.learner.max_grad_norm)
    recorder.row("pretrain.csv", {"demonstrations": len(pairs), "updates": st.updates,
                                  "first_loss": st.first_loss, "last_loss": st.last_loss,
                                  "accuracy": st.accuracy, "wall_s": round(time.perf_counter() - t0, 3)})


def pack_demos(codec: GridCodec, demos: Sequence[Demo]) -> dict[str, np.ndarray] | None:
    """The demonstrations, compact for a checkpoint: ``{"x": [n, C, W+1, H+1]`` grids as the codec's
    stored integers, ``"mask": [n, mask_bytes]`` bit-packed masks, ``"action": int64 [n]}``; ``None``
    when there are none."""
    if not demos:
        return None
    return {"x": np.stack([codec.compress(o.x) for o, _ in demos]),
            "mask": np.stack([codec.pack_mask(o.mask) for o, _ in demos]),
            "action": np.array([a for _, a in demos], dtype=np.int64)}


def unpack_demos(codec: GridCodec, state: dict[str, np.ndarray] | None) -> list[Demo]:
    """Inverse of :func:`pack_demos` (``[]`` for ``None``)."""
    if not state:
        return []
    grids = codec.decompress(state["x"]).numpy()
    masks = codec.unpack_masks(state["mask"]).astype(np.int8)
    return [(GridObservation(grids[i], masks[i]), int(state["action"][i])) for i in range(len(grids))]


__all__ = ["Demo", "clone_demonstrations", "demo_gap_range", "pack_demos", "plan_demonstrations", "unpack_demos"]
