"""Robustness evaluation: learners and the closed-loop planner under perturbations (thesis §5.3, Fig. 43–44).

* :func:`perturbed_env` — an environment of the same configuration whose physics is the
  perturbation's (weaker robots, robot torque, less friction);
* :func:`evaluate_checkpoint` — a checkpoint's success per gap under a
  :class:`~drystone.game.perturb.Perturbation` (forced start, action noise, physics), optionally
  recording episodes as ``drystone.episode/1`` files whose ``meta`` names the perturbation, so that a
  failure can be replayed and drawn (``drystone render``);
* :func:`evaluate_planner` — the same for the closed-loop planner (:mod:`drystone.plan.closed_loop`);
* :func:`sweep` — a perturbation swept over levels for several agents (checkpoints of a learner over
  seeds, and the planner): the cells, resumable, for ``drystone robustness``.

Episode ``i`` of gap ``g`` meets the same random replacements for every agent (the perturbation's
generator of index ``1000·g + i``; common random numbers), so differences between agents are theirs.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from drystone.envs.central import AssemblyEnv
from drystone.envs.parallel import AssemblyParallelEnv
from drystone.game.perturb import Perturbation, recorded_episode
from drystone.sim.atomic import write_atomic
from drystone.sim.episode_file import dumps_episode
from drystone.tasks.buckets import rates_by_bucket
from drystone.tasks.layouts import make_gap
from drystone.train.checkpoints import CHECKPOINT_NAME, Policy, load_policy
from drystone.train.evaluation import evaluate_learners
from drystone.train.rollout import Env, EpisodeResult

Record = Literal["none", "failures", "all"]
KINDS: dict[str, str] = {
    "forced": "forced start: random first actions K",
    "noise": "action noise ε",
    "robot_force": "robot force limit F",
    "robot_torque": "robot torque limit M",
    "friction": "friction μ",
}
"""Perturbation kinds a sweep can vary (a :class:`Perturbation` field) and their axis labels."""


def perturbed_env(env: Env, perturbation: Perturbation) -> Env:
    """A fresh environment like ``env`` whose tasks carry ``perturbation``'s physics (``env`` itself when
    the physics is not perturbed).

    Raises:
        ValueError: the layout's physics cannot be changed (a fixed structure file's grounds).
    """
    if not perturbation.physical:
        return env
    config = env.config.with_(layout=perturbation.layout(env.config.layout))
    if isinstance(env, AssemblyParallelEnv):
        return AssemblyParallelEnv(config, aggregation=env.aggregation)
    return AssemblyEnv(config)


def episode_file(env: Env, steps: Sequence[tuple[int, Any, int, Any, bool]], perturbation: Perturbation,
                 index: int, outcome: str, agent: str) -> str:
    """The ``drystone.episode/1`` text of one centralized evaluation episode
    (:func:`drystone.game.perturb.recorded_episode`).

    Raises:
        ValueError: a decentralized episode (simultaneous rounds are not sequential episode files).
    """
    if not isinstance(env, AssemblyEnv):
        raise ValueError("only centralized episodes can be recorded: the episode format is sequential")
    return dumps_episode(recorded_episode(env.action_set, steps, perturbation, index, outcome, agent))


@dataclass(frozen=True)
class CellResult:
    """One agent (one seed) at one perturbation.

    Attributes:
        success: success rate per gap.
        episodes: episodes per gap.
        recorded: episode files written.
        seconds: wall time.
        mean_return: mean return per gap (learners; empty for the planner).
    """

    success: dict[int, float]
    episodes: int
    recorded: list[str] = field(default_factory=list)
    seconds: float = 0.0
    mean_return: dict[int, float] = field(default_factory=dict)

    @property
    def buckets(self) -> dict[str, float]:
        """Mean success per gap bucket (:data:`drystone.tasks.buckets.GAP_BUCKETS`)."""
        return rates_by_bucket(self.success)

    @property
    def mean(self) -> float:
        """Mean success over the gaps."""
        return float(np.mean(list(self.success.values()))) if self.success else math.nan


def episode_recorder(env: Env, perturbation: Perturbation, agent: str, record: Record, folder: Path | None,
                     written: list[str]) -> Callable[[str, int, int, EpisodeResult, list[Any]], None] | None:
    """The ``on_episode`` sink of :func:`drystone.train.evaluation.evaluate_policy` that writes the
    ``record`` episodes (``"failures"`` or ``"all"``) into ``folder`` as ``AGENT-POLICY-gapG-epI-OUTCOME.json``
    (:func:`episode_file`) and appends their paths to ``written``; ``None`` when nothing is recorded.

    Raises:
        ValueError: recording a decentralized run.
    """
    if record == "none" or folder is None:
        return None
    if not isinstance(env, AssemblyEnv):
        raise ValueError("recording episodes needs a centralized run (the episode format is sequential)")

    def sink(policy: str, gap: int, i: int, result: EpisodeResult, steps: list[Any]) -> None:
        if record == "failures" and result.success:
            return
        if not steps:
            return
        index = 1000 * gap + i
        name = f"{agent}-{policy}-gap{gap}-ep{i}-{'success' if result.success else 'failure'}.json"
        text = episode_file(env, steps, perturbation, index, "success" if result.success else "failure", agent)
        written.append(str(write_atomic(folder / name, text)))

    return sink


def evaluate_checkpoint(checkpoint: Path | str | Policy, perturbation: Perturbation, gaps: Sequence[int] | None = None,
                        episodes: int = 10, policy: Literal["greedy", "stochastic"] = "greedy", seed: int = 0,
                        record: Record = "none", record_dir: Path | str | None = None,
                        agent: str = "agent") -> CellResult:
    """A checkpoint's success per gap under ``perturbation``.

    Args:
        checkpoint: a ``checkpoint.pt``, its run directory, or a loaded :class:`Policy`.
        gaps: the gaps (default every gap of the checkpoint's task).
        episodes: episodes per gap.
        policy: ``"greedy"`` (argmax; the perturbation is then the only randomness) or ``"stochastic"``.
        seed: seed of the stochastic policy's generators (:func:`drystone.train.evaluation.seeded_generators`).
        record: which episodes to write to ``record_dir`` as ``drystone.episode/1`` files.
        agent: the agent's name in the recorded files.

    Raises:
        ValueError: a gap the checkpoint's task does not have, or recording a decentralized run.
    """
    t0 = time.perf_counter()
    pol = checkpoint if isinstance(checkpoint, Policy) else load_policy(_checkpoint_path(checkpoint))
    gaps = list(pol.gaps if gaps is None else gaps)
    bad = [g for g in gaps if g not in pol.gaps]
    if bad:
        raise ValueError(f"gap {bad[0]} is not a gap of the checkpoint's task ({pol.gaps[0]}..{pol.gaps[-1]})")
    env = perturbed_env(pol.env, perturbation)
    written: list[str] = []
    folder = None if record_dir is None else Path(record_dir)
    if folder is not None and record != "none":
        folder.mkdir(parents=True, exist_ok=True)
    sink = episode_recorder(env, perturbation, agent, record, folder, written)
    stats = evaluate_learners(env, pol.observer, pol.learners, gaps, {policy: episodes}, seed,
                              perturbation=perturbation, on_episode=sink)[policy]
    return CellResult({g: s.success_rate for g, s in stats.items()}, episodes, written, time.perf_counter() - t0,
                      {g: s.mean_return for g, s in stats.items()})


def evaluate_planner(setup: str, perturbation: Perturbation, gaps: Sequence[int], episodes: int = 10,
                     budget: float = 10.0, seed: int = 0, mode: str = "last", record: Record = "none",
                     record_dir: Path | str | None = None, agent: str = "planner",
                     on_episode: Callable[[int, int, bool], None] | None = None,
                     lp_budget: int | None = None) -> CellResult:
    """The closed-loop planner's success per gap under ``perturbation`` (:func:`drystone.plan.closed_loop.closed_loop`,
    ``budget`` seconds per planner call), on the centralized game of ``setup``.

    Args:
        on_episode: called after each episode with ``(gap, i, success)`` (progress).
        lp_budget: also stop each planner call after this many LP solves (with ``budget=math.inf``
            the cell does not depend on the machine's speed or load).
    """
    from drystone.envs.registration import make_config
    from drystone.plan.closed_loop import closed_loop

    t0 = time.perf_counter()
    cfg = make_config(setup, mode=mode)
    env = AssemblyEnv(cfg.with_(layout=perturbation.layout(cfg.layout)))
    folder = None if record_dir is None else Path(record_dir)
    if folder is not None and record != "none":
        folder.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    success: dict[int, float] = {}
    for g in gaps:
        wins = 0
        task = make_gap(env.config.layout, g)
        for i in range(episodes):
            r = closed_loop(env, task, perturbation, 1000 * g + i, budget, seed, lp_budget=lp_budget)
            wins += r.success
            if folder is not None and (record == "all" or (record == "failures" and not r.success)) and r.steps:
                name = f"{agent}-gap{g}-ep{i}-{'success' if r.success else 'failure'}.json"
                text = episode_file(env, r.steps, perturbation, 1000 * g + i, "success" if r.success else "failure",
                                    agent)
                written.append(str(write_atomic(folder / name, text)))
            if on_episode is not None:
                on_episode(g, i, r.success)
        success[g] = wins / episodes if episodes else math.nan
    return CellResult(success, episodes, written, time.perf_counter() - t0)


def _checkpoint_path(path: Path | str) -> Path:
    p = Path(path)
    return p / CHECKPOINT_NAME if p.is_dir() else p


# ------------------------------------------------------------------------------------------ sweeps
@dataclass(frozen=True)
class Agent:
    """One line of a sweep: a learner's checkpoints (one per training seed) or the planner.

    Attributes:
        name: the label in tables and plots.
        checkpoints: run directories or checkpoint files (empty for the planner).
        planner: the closed-loop planner instead of checkpoints.
    """

    name: str
    checkpoints: tuple[str, ...] = ()
    planner: bool = False

    def runs(self) -> list[str]:
        """What a cell is evaluated for: each checkpoint, or ``"planner"``."""
        return ["planner"] if self.planner else list(self.checkpoints)


def level_perturbation(kind: str, level: float, seed: int) -> Perturbation:
    """The perturbation of ``kind`` (a key of :data:`KINDS`) at ``level``.

    Raises:
        ValueError: an unknown kind or a bad level (as :class:`Perturbation`).
    """
    if kind not in KINDS:
        raise ValueError(f"unknown perturbation kind {kind!r}; choose one of {', '.join(KINDS)}")
    if kind == "forced":
        if level != int(level):
            raise ValueError(f"forced levels are whole numbers of actions, got {level}")
        return Perturbation(forced=int(level), seed=seed)
    return replace(Perturbation(seed=seed), **{kind: float(level)})


def sweep(agents: Sequence[Agent], kind: str, levels: Sequence[float], out: Path | str, *, setup: str | None = None,
          gaps: Sequence[int] | None = None, episodes: int = 10, seed: int = 0, planner_budget: float = 10.0,
          record: Record = "failures", on_cell: Callable[[str, str, float, CellResult], None] | None = None,
          should_stop: Callable[[], bool] | None = None, planner_lp: int | None = None) -> dict[str, Any]:
    """Evaluate every agent's every run at every level; cells already in ``out/results.json`` are kept
    (a stopped sweep resumes where it stopped); the file is rewritten atomically after every cell.

    Args:
        agents: the lines.
        kind, levels: the perturbation swept (:func:`level_perturbation`); level 0 of ``forced``/
            ``noise`` (or no level) is the unperturbed baseline.
        out: folder of ``results.json`` and, with ``record``, ``episodes/`` (the recorded episodes).
        setup: the planner's setup (default the first checkpoint's).
        gaps: the gaps (default every gap of the setup).
        episodes: episodes per gap and cell (greedy policies).
        planner_budget: seconds per planner call (``math.inf`` with ``planner_lp``).
        planner_lp: LP solves per planner call (``None``: seconds only): the planner's cells then do not
            depend on the machine's speed or load.

    Returns:
        the results document: ``{"kind", "levels", "gaps", "episodes", "seed", "cells": [{"agent",
        "run", "level", "success": {gap: rate}, "seconds"}]}``.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "results.json"
    doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    if doc and (doc.get("kind") != kind or doc.get("episodes") != episodes or doc.get("seed") != seed):
        raise ValueError(f"{path} holds a sweep of {doc.get('kind')} with {doc.get('episodes')} episodes and seed "
                         f"{doc.get('seed')}; choose another --out or the same settings")
    seconds = planner_budget if math.isfinite(planner_budget) else None  # (JSON has no infinity)
    if doc and any(c.get("run") == "planner" for c in doc.get("cells", [])) and (
            doc.get("planner_budget", seconds) != seconds or doc.get("planner_lp") != planner_lp):
        raise ValueError(f"{path} holds planner cells made with a budget of {doc.get('planner_budget')} s and "
                         f"{doc.get('planner_lp')} LP solves per call; choose another --out or the same budgets")
    if setup is None or gaps is None:
        first = next((c for a in agents for c in a.checkpoints), None)
        if first is not None:
            pol = load_policy(_checkpoint_path(first))
            setup = setup or pol.cfg.setup
            gaps = list(pol.gaps) if gaps is None else gaps
        elif setup is None:
            raise ValueError("give setup=... for a sweep of the planner alone")
    if gaps is None:
        from drystone.envs.registration import make_config
        from drystone.tasks.layouts import gap_range

        lo_hi = gap_range(make_config(setup).layout)
        if lo_hi is None:
            raise ValueError(f"setup {setup!r} has no gaps")
        gaps = list(range(lo_hi[0], lo_hi[1] + 1))
    cells: list[dict[str, Any]] = list(doc.get("cells", []))
    done = {(c["agent"], c["run"], float(c["level"])) for c in cells}
    doc = {"kind": kind, "label": KINDS[kind], "levels": [float(v) for v in levels], "setup": setup,
           "gaps": list(gaps), "episodes": episodes, "seed": seed, "planner_budget": seconds,
           "planner_lp": planner_lp, "cells": cells}
    for level in levels:
        perturbation = level_perturbation(kind, level, seed)
        for agent in agents:
            for run in agent.runs():
                if (agent.name, run, float(level)) in done:
                    continue
                if should_stop is not None and should_stop():
                    return doc
                rec_dir = folder / "episodes" / f"{kind}-{level:g}"
                if agent.planner:
                    assert setup is not None
                    cell = evaluate_planner(setup, perturbation, gaps, episodes, planner_budget, seed, record=record,
                                            record_dir=rec_dir, agent=agent.name, lp_budget=planner_lp)
                else:
                    cell = evaluate_checkpoint(run, perturbation, gaps, episodes, seed=seed, record=record,
                                               record_dir=rec_dir, agent=f"{agent.name}-{Path(run).name}")
                cells.append({"agent": agent.name, "run": run, "level": float(level),
                              "success": {str(g): v for g, v in cell.success.items()},
                              "seconds": round(cell.seconds, 2), "recorded": len(cell.recorded)})
                write_atomic(path, json.dumps(doc, indent=1) + "\n")
                if on_cell is not None:
                    on_cell(agent.name, run, float(level), cell)
    return doc


def summarize(doc: Mapping[str, Any]) -> dict[str, dict[float, dict[str, tuple[float, float, float]]]]:
    """``{agent: {level: {bucket or "all": (mean, min, max) over the agent's runs}}}`` of a results
    document (:func:`sweep`)."""
    out: dict[str, dict[float, dict[str, tuple[float, float, float]]]] = {}
    by: dict[tuple[str, float], list[dict[int, float]]] = {}
    for c in doc["cells"]:
        by.setdefault((c["agent"], float(c["level"])), []).append({int(g): float(v) for g, v in c["success"].items()})
    for (agent, level), runs in by.items():
        rows: dict[str, list[float]] = {}
        for success in runs:
            for b, v in rates_by_bucket(success).items():
                rows.setdefault(b, []).append(v)
            rows.setdefault("all", []).append(float(np.mean(list(success.values()))))
        out.setdefault(agent, {})[level] = {b: (float(np.mean(v)), float(min(v)), float(max(v))) for b, v in rows.items()}
    return out


def _cell(cols: Mapping[str, tuple[float, float, float]], b: str) -> str:
    if b not in cols:
        return "–"
    m, lo, hi = cols[b]
    return f"{100 * m:.0f} %" if lo == hi else f"{100 * m:.0f} % ({100 * lo:.0f}–{100 * hi:.0f})"


def table(doc: Mapping[str, Any]) -> str:
    """A Markdown table of :func:`summarize`: one row per agent and level, one column per gap bucket
    and "all", each ``mean (min–max)`` over the agent's runs."""
    summary = summarize(doc)
    buckets = list(dict.fromkeys(b for lv in summary.values() for cols in lv.values() for b in cols if b != "all"))
    head = f"| agent | {doc['kind']} | " + " | ".join(f"gaps {b}" for b in buckets) + " | all gaps | runs |"
    lines = [head, "|" + "---|" * (len(buckets) + 4)]
    runs = {(c["agent"]) for c in doc["cells"]}
    n_runs = {a: len({c["run"] for c in doc["cells"] if c["agent"] == a}) for a in runs}
    for agent, levels in summary.items():
        for level in sorted(levels):
            cols = levels[level]
            lines.append(f"| {agent} | {level:g} | " + " | ".join(_cell(cols, b) for b in buckets)
                         + f" | {_cell(cols, 'all')} | {n_runs[agent]} |")
    return "\n".join(lines) + "\n"


def plot(doc: Mapping[str, Any], path: Path | str, title: str | None = None) -> Path:
    """Success (mean over the gaps) against the level, one line per agent with its min–max band over
    runs (``.png`` or ``.svg``); ``title`` replaces the default (setup, gaps, episodes)."""
    from drystone.render import plot_metric_curves

    curves: dict[str, list[tuple[list[float], list[float]]]] = {}
    for agent in dict.fromkeys(c["agent"] for c in doc["cells"]):
        for run in dict.fromkeys(c["run"] for c in doc["cells"] if c["agent"] == agent):
            pts = sorted((float(c["level"]), float(np.mean([float(v) for v in c["success"].values()])))
                         for c in doc["cells"] if c["agent"] == agent and c["run"] == run)
            curves.setdefault(agent, []).append(([x for x, _ in pts], [y for _, y in pts]))
    title = title or f"{doc['setup']}, gaps {doc['gaps'][0]}–{doc['gaps'][-1]}, {doc['episodes']} episodes per gap"
    return plot_metric_curves({title: curves}, path, xlabel=doc.get("label", doc["kind"]), ylabel="success rate",
                              size=(720, 420), points=None, ylim=(-0.02, 1.02))


__all__ = ["KINDS", "Agent", "CellResult", "episode_file", "episode_recorder", "evaluate_checkpoint", "evaluate_planner",
           "level_perturbation", "perturbed_env", "plot", "summarize", "sweep", "table"]
