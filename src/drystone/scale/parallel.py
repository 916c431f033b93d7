"""Evaluation of a checkpoint and planning over many gaps, serially or one Ray task per gap.

Both give the same results serially and on Ray for the same seed: a gap's evaluation episodes draw from
their own generator (:func:`drystone.train.evaluation.gap_generator`), and the planner is deterministic for a
seed as long as its search ends within its time budget (a search cut off by the budget on a loaded
machine can end elsewhere).  Ray is imported only when ``use_ray`` is true; torch only by evaluation.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from drystone.plan.planner import GapPlan, check_budgets, check_gaps, plan_gap
from drystone.plan.registry import get_search
from drystone.scale._ray import ray_session

if TYPE_CHECKING:
    from drystone.train.evaluation import GapStats


# ------------------------------------------------------------------------------------------ evaluation
def _eval_worker(checkpoint: str, gaps: list[int], episodes: dict[str, int], seed: int
                 ) -> dict[str, dict[int, GapStats]]:
    from drystone.train.checkpoints import load_policy
    from drystone.train.evaluation import evaluate_learners

    policy = load_policy(checkpoint)
    return evaluate_learners(policy.env, policy.observer, policy.learners, gaps, episodes, seed)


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
    from drystone.train.checkpoints import CHECKPOINT_NAME, load_policy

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
def plan_gaps(setup: str, gaps: Sequence[int], mode: str = "last", budget: float = 60.0, seed: int = 0,
              algorithm: str = "portfolio", out_dir: Path | str | None = None, use_ray: bool = False,
              address: str | None = None, num_cpus: int | None = None, temp_dir: Path | str | None = None,
              lp_budget: int | None = None) -> list[GapPlan]:
    """Plan every gap of ``gaps`` (:func:`drystone.plan.plan_gap` each, ``budget`` seconds per gap).

    Args:
        setup, mode, budget, seed, algorithm, lp_budget: as :func:`drystone.plan.plan_gap` (which plans
            each gap; with ``lp_budget`` and ``budget=math.inf`` the plans do not depend on the machines).
        gaps: gaps in side lengths (repeats dropped; planned in increasing order).
        out_dir: when given, each plan found is written (atomically, by this process) to
            ``out_dir/gapN.json`` as a ``drystone.episode/1`` file.
        use_ray: one Ray task per gap; else one gap after another in this process.
        address, num_cpus, temp_dir: the Ray session (:func:`drystone.scale.ray_session`), when ``use_ray``.

    Returns:
        one :class:`GapPlan` per gap, in increasing gap order; equal (:meth:`GapPlan.key`) serially and on
        Ray when every search ends within its seconds (always with an LP budget alone).

    Raises:
        ValueError: as :func:`drystone.plan.plan_gap`, checked for every gap before anything runs.
        RayNotInstalled: ``use_ray`` without Ray.
    """
    chosen = sorted(set(gaps))
    check_gaps(setup, chosen)
    check_budgets(budget, lp_budget)
    get_search(algorithm)  # an unknown search fails before Ray starts
    if use_ray:
        with ray_session(address, num_cpus, temp_dir) as ray:
            task = ray.remote(num_cpus=1)(plan_gap)
            results: list[GapPlan] = ray.get([task.remote(setup, g, mode, budget, seed, algorithm, lp_budget=lp_budget)
                                              for g in chosen])
    else:
        results = [plan_gap(setup, g, mode, budget, seed, algorithm, lp_budget=lp_budget) for g in chosen]
    if out_dir is not None:
        from drystone.sim.episode_file import write_episode

        Path(out_dir).mkdir(parents=True, exist_ok=True)
        for r in results:
            if r.episode is not None:
                write_episode(r.episode, Path(out_dir) / f"gap{r.gap}.json")
    return results


__all__ = ["GapPlan", "check_gaps", "evaluate_checkpoint", "plan_gap", "plan_gaps"]
