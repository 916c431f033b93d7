"""Evaluation of a checkpoint and planning over many gaps, serially or one Ray task per gap.

Both give the same results serially and on Ray for the same seed: a gap's evaluation episodes draw from
their own generator (:func:`drystone.train.evaluation.gap_generator`), and the planner is deterministic for a
seed as long as its search ends within its time budget (a search cut off by the budget on a loaded
machine can end elsewhere).  Ray is imported only when ``use_ray`` is true; torch only by evaluation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drystone.scale._ray import ray_session

if TYPE_CHECKING:
    from drystone.sim.episode import EpisodeSpec
    from drystone.train.loop import GapStats

MODES = {"greedy": "greedy", "stochastic": "explore"}
"""Evaluation policy name → the learners' act mode."""


# ------------------------------------------------------------------------------------------ evaluation
def _eval_worker(checkpoint: str, gaps: list[int], episodes: dict[str, int], seed: int
                 ) -> dict[str, dict[int, GapStats]]:
    from drystone.train.evaluation import evaluate_seeded
    from drystone.train.loop import load_policy

    policy = load_policy(checkpoint)
    out: dict[str, dict[int, GapStats]] = {}
    for name, n in episodes.items():
        if n > 0:
            out[name] = evaluate_seeded(policy.env, policy.observer, policy.learners, gaps,  # type: ignore[arg-type]
                                        MODES[name], n, seed)  # type: ignore[arg-type]
    return out


def evaluate_checkpoint(checkpoint: Path | str, episodes: int = 10, seed: int = 0, gaps: Sequence[int] | None = None,
                        greedy_episodes: int = 1, use_ray: bool = False, address: str | None = None,
                        num_cpus: int | None = None, temp_dir: Path | str | None = None
                        ) -> dict[str, dict[int, GapStats]]:
    """Evaluate a checkpoint on every gap of its task, as ``drystone eval`` does.

    Args:
        checkpoint: a ``checkpoint.pt`` (or the run directory holding it).
        episodes: stochastic-policy episodes per gap (0: none).
        seed: seed of the policies' sampling; gap ``g`` uses :func:`~drystone.train.evaluation.gap_generator`
            ``(seed, g)``.
        gaps: the gaps (default: the checkpoint's whole gap range).
        greedy_episodes: greedy-policy episodes per gap (0: none; more than 1 only repeats a
            deterministic policy).
        use_ray: one Ray task per gap (each loads the checkpoint; the file must be readable from every
            node); else all gaps in this process.
        address, num_cpus, temp_dir: the Ray session (:func:`drystone.scale.ray_session`), when
            ``use_ray``.

    Returns:
        ``{"greedy": {gap: GapStats}, "stochastic": {gap: GapStats}}`` (a policy with 0 episodes left out;
        gaps in increasing order).  Serial and Ray results are equal.

    Raises:
        FileNotFoundError, drystone.train.config.ConfigError: no readable checkpoint (checked before Ray
            starts).
        ValueError: negative episode counts, or a gap outside the checkpoint's range.
        RayNotInstalled: ``use_ray`` without Ray.
    """
    from drystone.train.loop import CHECKPOINT_NAME, load_policy

    path = Path(checkpoint)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if episodes < 0 or greedy_episodes < 0:
        raise ValueError(f"episode counts must be >= 0, got {episodes} stochastic and {greedy_episodes} greedy")
    policy = load_policy(path)
    known = policy.gaps
    chosen = sorted(set(gaps)) if gaps is not None else list(known)
    bad = [g for g in chosen if g not in known]
    if bad:
        raise ValueError(f"gaps {bad} are outside the checkpoint's gaps {known[0]}..{known[-1]}" if known
                         else "the checkpoint's layout has no gaps to evaluate")
    counts = {"greedy": greedy_episodes, "stochastic": episodes}
    if not use_ray:
        return _eval_worker(str(path), chosen, counts, seed)
    del policy
    with ray_session(address, num_cpus, temp_dir) as ray:
        task = ray.remote(num_cpus=1)(_eval_worker)
        parts = ray.get([task.remote(str(path.resolve()), [g], counts, seed) for g in chosen])
    out: dict[str, dict[int, GapStats]] = {}
    for part in parts:
        for name, stats in part.items():
            out.setdefault(name, {}).update(stats)
    return {name: dict(sorted(stats.items())) for name, stats in out.items()}


# -------------------------------------------------------------------------------------------- planning
@dataclass(frozen=True)
class GapPlan:
    """The planner's result on one gap of a setup.

    Attributes:
        setup, gap, mode, seed: what was planned (gap in side lengths).
        found: a plan was found (and replays to a success).
        n_blocks: blocks of the plan (0 when none).
        nodes, lp_solves: search effort over all attempts.
        seconds: wall time of the search (s); the only field that differs between equal runs.
        episode: the plan as a ``drystone.episode/1`` spec, or ``None``.
        message: why there is no plan (closest approach ``d*`` and largest robot force), else ``""``.
    """

    setup: str
    gap: int
    mode: str
    seed: int
    found: bool
    n_blocks: int
    nodes: int
    lp_solves: int
    seconds: float
    episode: EpisodeSpec | None
    message: str = ""

    def key(self) -> tuple[Any, ...]:
        """Everything but :attr:`seconds`: equal for equal searches."""
        return (self.setup, self.gap, self.mode, self.seed, self.found, self.n_blocks, self.nodes,
                self.lp_solves, self.episode, self.message)


def check_gaps(setup: str, gaps: Sequence[int]) -> None:
    """Raise ``ValueError`` (one line) when ``setup`` is unknown, has no gap range, or a gap is outside it."""
    from drystone.envs.registration import make_config

    try:
        layout = make_config(setup).layout
    except KeyError as exc:
        raise ValueError(exc.args[0]) from None
    lo, hi = getattr(layout, "gaps", (None, None))
    if getattr(layout, "make", None) is None or lo is None:
        raise ValueError(f"setup {setup!r} has no gap range to plan over")
    bad = [g for g in gaps if not lo <= g <= hi]
    if bad or not gaps:
        raise ValueError(f"gaps must be in {lo}..{hi} for setup {setup}, got {list(gaps)}")


def plan_gap(setup: str, gap: int, mode: str = "last", budget: float = 60.0, seed: int = 0,
             algorithm: str = "portfolio") -> GapPlan:
    """Plan one gap of a named setup, as ``drystone plan --gap`` does (without Ray).

    Args:
        setup: ``quick``, ``exp5.1``, ``exp5.2`` or ``exp5.3``.
        gap: the gap in side lengths (in the setup's range).
        mode: ``"last"`` or ``"any"`` support.
        budget: seconds for the whole search (> 0).
        seed: the search's seed.
        algorithm: ``"portfolio"``, ``"beam"`` or ``"mcts"``.

    Raises:
        ValueError: unknown setup, gap out of range, or a budget that is not a positive number.
    """
    from drystone.envs.registration import make_config
    from drystone.plan.planner import plan, plan_episode

    check_gaps(setup, [gap])
    if not math.isfinite(budget) or budget <= 0:
        raise ValueError(f"the budget must be a positive number of seconds, got {budget}")
    cfg = make_config(setup)
    task = cfg.layout.make(gap)  # type: ignore[attr-defined]
    result = plan(task.structure, cfg.block_shapes, mode=mode, start_ground=task.start_ground,  # type: ignore[arg-type]
                  budget=budget, seed=seed, algorithm=algorithm, max_blocks=cfg.max_blocks)  # type: ignore[arg-type]
    if result.plan is None:
        best = min((a.best_dstar for a in result.attempts), default=float("nan"))
        force = max((a.max_robot_force for a in result.attempts), default=0.0)
        msg = (f"no plan within {budget:g} s: closest approach d* = {best:.2f}, "
               f"largest robot force needed {force:.1f}")
        return GapPlan(setup, gap, mode, seed, False, 0, result.nodes, result.lp_solves, result.seconds, None, msg)
    found = result.plan
    spec = plan_episode(task.structure, found, cfg.block_shapes,
                        title=f"{setup}, gap {gap}: {found.n_blocks} blocks", source="drystone plan",
                        gap=gap, setup=setup, mode=mode, seed=seed)
    return GapPlan(setup, gap, mode, seed, True, found.n_blocks, result.nodes, result.lp_solves, result.seconds,
                   spec)


def plan_gaps(setup: str, gaps: Sequence[int], mode: str = "last", budget: float = 60.0, seed: int = 0,
              algorithm: str = "portfolio", out_dir: Path | str | None = None, use_ray: bool = False,
              address: str | None = None, num_cpus: int | None = None, temp_dir: Path | str | None = None
              ) -> list[GapPlan]:
    """Plan every gap of ``gaps`` (:func:`plan_gap` each, ``budget`` seconds per gap).

    Args:
        setup, mode, budget, seed, algorithm: as :func:`plan_gap`.
        gaps: gaps in side lengths (repeats dropped; planned in increasing order).
        out_dir: when given, each plan found is written (atomically, by this process) to
            ``out_dir/gapN.json`` as a ``drystone.episode/1`` file.
        use_ray: one Ray task per gap; else one gap after another in this process.
        address, num_cpus, temp_dir: the Ray session (:func:`drystone.scale.ray_session`), when ``use_ray``.

    Returns:
        one :class:`GapPlan` per gap, in increasing gap order; equal (:meth:`GapPlan.key`) serially and on
        Ray when every search ends within its budget.

    Raises:
        ValueError: as :func:`plan_gap`, checked for every gap before anything runs.
        RayNotInstalled: ``use_ray`` without Ray.
    """
    chosen = sorted(set(gaps))
    check_gaps(setup, chosen)
    if not math.isfinite(budget) or budget <= 0:
        raise ValueError(f"the budget must be a positive number of seconds, got {budget}")
    if use_ray:
        with ray_session(address, num_cpus, temp_dir) as ray:
            task = ray.remote(num_cpus=1)(plan_gap)
            results: list[GapPlan] = ray.get([task.remote(setup, g, mode, budget, seed, algorithm) for g in chosen])
    else:
        results = [plan_gap(setup, g, mode, budget, seed, algorithm) for g in chosen]
    if out_dir is not None:
        from drystone.sim.episode import write_episode

        Path(out_dir).mkdir(parents=True, exist_ok=True)
        for r in results:
            if r.episode is not None:
                write_episode(r.episode, Path(out_dir) / f"gap{r.gap}.json")
    return results


__all__ = ["MODES", "GapPlan", "check_gaps", "evaluate_checkpoint", "plan_gap", "plan_gaps"]
