"""Condensed learning results: every run below a root in one JSON-able dict, tables and figures.

:func:`condense` reads the run directories (``config.json``, ``eval.csv``, ``episodes.csv``,
``train.csv``, ``pretrain.csv``) into a dict of final per-gap evaluations and down-sampled curves (a
few hundred kB for dozens of runs); :func:`write_tables` (through :func:`drystone.train.tables.bucket_table`)
and :func:`draw` work from that dict only, so the figures of ``docs/results.md`` can be redrawn without
the runs (``docs/figures/make_learning_figures.py``) and ``drystone sweep`` draws the same ones for its
own root.
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path
from typing import Any

from drystone.sim.atomic import write_atomic
from drystone.tasks.buckets import GAP_BUCKETS
from drystone.train.tables import RunRates, bucket_table

CURVE_POINTS = 120
METRICS = ("reward", "v_target", "v_target_no_entropy", "policy_entropy", "alpha", "q_0", "value")


def _downsample(xs: list[float], ys: list[float], n: int = CURVE_POINTS) -> tuple[list[float], list[float]]:
    if len(xs) <= n:
        return xs, ys
    step = len(xs) / n
    idx = sorted({min(len(xs) - 1, int(i * step)) for i in range(n)} | {len(xs) - 1})
    return [xs[i] for i in idx], [ys[i] for i in idx]


def condense(root: Path, finished_only: bool = True) -> dict[str, Any]:
    """Every run below ``root``: final per-gap success (greedy and stochastic), curves, metrics.

    Args:
        finished_only: leave out runs whose ``status.json`` does not say ``finished`` (still running,
            interrupted or failed), so that every row of a table has spent its whole budget.
    """
    from drystone.train.experiments import collect
    from drystone.train.records import read_csv

    runs = []
    for r in collect(root):
        if finished_only and not r.finished:
            continue
        eps = read_csv(r.out_dir / "episodes.csv")
        steps = [float(e["env_steps"]) for e in eps]
        gaps = sorted(int(k.removeprefix("success_ema_gap")) for k in (eps[0] if eps else {})
                      if k.startswith("success_ema_gap"))
        curves = {}
        for g in gaps:
            xs, ys = _downsample(steps, [float(e[f"success_ema_gap{g}"]) for e in eps])
            curves[str(g)] = [xs, ys]
        metrics = {}
        try:
            train = read_csv(r.out_dir / "train.csv")
        except FileNotFoundError:
            train = []
        for m in METRICS:
            rows = [t for t in train if t.get(m) not in (None, "")]
            if rows:
                xs, ys = _downsample([float(t["env_steps"]) for t in rows], [float(t[m]) for t in rows])
                metrics[m] = [xs, ys]
        evals = read_csv(r.out_dir / "eval.csv")
        last = max(int(e["episode"]) for e in evals)
        final: dict[str, dict[str, list[float]]] = {}
        for e in evals:
            if int(e["episode"]) == last and e["gaps"].isdigit():
                final.setdefault(e["policy"], {})[e["gaps"]] = [float(e["success_rate"]), int(e["episodes"])]
        pre = {}
        if (r.out_dir / "pretrain.csv").exists():
            pre = read_csv(r.out_dir / "pretrain.csv")[0]
        first: dict[str, dict[str, list[float]]] = {}
        for e in evals:  # the cloned policy, before reinforcement learning (demos=bc/both)
            if e["episode"] == "0" and e["gaps"].isdigit():
                first.setdefault(e["policy"], {})[e["gaps"]] = [float(e["success_rate"]), int(e["episodes"])]
        planned: list[int] = []
        if (r.out_dir / "demos.csv").exists():
            planned = sorted({int(d["gap"]) for d in read_csv(r.out_dir / "demos.csv") if d["planned"] == "True"})
        cfg = json.loads((r.out_dir / "config.json").read_text())
        runs.append({"label": r.label, "preset": r.preset, "seed": r.seed, "finished": r.finished,
                     "episodes": r.episodes, "env_steps": r.env_steps, "wall_s": r.wall_s,
                     "setup": cfg["setup"], "algo": cfg["algo"], "encoder": cfg["encoder"],
                     "training": cfg["training"], "final": final, "before_rl": first,
                     "pretrain": pre, "demo_gaps": planned, "curves": curves, "metrics": metrics})
    return {"machine": f"{os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}",
            "runs": runs}


def counts(runs: list[dict[str, Any]], policy: str, key: str = "final") -> dict[int, tuple[int, int]]:
    """Gap → (successes, episodes) summed over runs (success rate × episodes per run)."""
    out: dict[int, list[int]] = {}
    for r in runs:
        for g, (rate, n) in r[key].get(policy, {}).items():
            c = out.setdefault(int(g), [0, 0])
            c[0] += round(rate * n)
            c[1] += int(n)
    return {g: (a, b) for g, (a, b) in out.items()}


def bucket_curves(run: dict[str, Any], lo: int, hi: int) -> tuple[list[float], list[float]] | None:
    """Mean training-success EMA of the gaps in ``[lo, hi]`` against environment steps."""
    members = [v for g, v in run["curves"].items() if lo <= int(g) <= hi]
    if not members:
        return None
    xs = members[0][0]
    ys = [sum(m[1][i] for m in members) / len(members) for i in range(len(xs))]
    return xs, ys


def thesis_groups(data: dict[str, Any]) -> dict[str, tuple[str, list[str]]]:
    """The figures of docs/results.md: file name → (title, run labels)."""
    demo = sorted({r["label"] for r in data["runs"] if r["label"].startswith("exp5.3-sac-cpu+")})
    return {
        "learning-exp51": ("exp 5.1 (20×15, μ 0.5, gaps 1–10): encoders, final greedy policy",
                           ["exp5.1-od-cpu", "exp5.1-oi-cpu", "exp5.1-gnn-cpu"]),
        "learning-exp52": ("exp 5.2 (15×15, hexagons, any support, gaps 1–7): final greedy policy",
                           ["exp5.2-central-cpu", "exp5.2-decentral-cpu"]),
        "learning-exp53": ("exp 5.3 (30×20, μ 0.7, gaps 1–19): final greedy policy",
                           ["exp5.3-sac-cpu", "exp5.3-a2c-cpu"]),
        "learning-demos": ("exp 5.3 SAC with planner demonstrations: final greedy policy",
                           ["exp5.3-sac-cpu", *demo]),
    }


def figure_label(label: str) -> str:
    """The short name of run label ``label`` on a figure: ``exp5.3-sac-cpu+demos-both`` → ``5.3 sac+both``
    (the experiment kept, so that ``exp5.1-exit`` and ``exp5.3-exit`` stay two bars)."""
    for prefix in ("exp5.1-", "exp5.2-", "exp5.3-"):
        if label.startswith(prefix):
            label = f"{prefix[3:6]} {label[len(prefix):]}"
            break
    return label.replace("-cpu", "").replace("+demos-", "+")


def draw(data: dict[str, Any], out: Path, groups: dict[str, tuple[str, list[str]]] | None = None,
         metrics_of: str | None = "learning-exp53") -> list[Path]:
    """Draw the figures of ``data`` (:func:`condense`) into ``out``; returns their paths.

    Args:
        groups: figure name → (title, run labels); for each, ``NAME.png`` (stacked bars of the final
            greedy success per gap bucket, thesis Fig. 25/31) and ``curves-NAME.png`` (training
            success per bucket against environment steps, mean and min–max over seeds, Fig. 38).
            Default: one group ``success`` of every label.
        metrics_of: the group whose learner metrics (batch reward, V′ with and without entropy,
            entropy, α; Fig. 36–37) go into ``metrics-NAME.png`` (``None``: none).
    """
    from drystone.render.plots import plot_metric_curves, plot_success_by_gap

    runs = data["runs"]
    made: list[Path] = []
    out.mkdir(parents=True, exist_ok=True)
    if groups is None:
        groups = {"success": ("final greedy policy", sorted({r["label"] for r in runs}))}
        if metrics_of not in groups:
            metrics_of = "success"

    for name, (title, labels) in groups.items():
        results = {figure_label(lb): counts([r for r in runs if r["label"] == lb], "greedy") for lb in labels
                   if any(r["label"] == lb for r in runs)}
        if results:
            made.append(plot_success_by_gap(results, out / f"{name}.png", title=title, size=(1000, 420)))
    # thesis Fig. 38 / 25-style curves: training success per bucket against steps
    for name, (_, labels) in groups.items():
        panels: dict[str, dict[str, list[Any]]] = {}
        for bucket in GAP_BUCKETS:
            per: dict[str, list[Any]] = {}
            for lb in labels:
                cs = [c for r in runs if r["label"] == lb if (c := bucket_curves(r, bucket.lo, bucket.hi)) is not None]
                if cs:
                    per[figure_label(lb)] = cs
            if per:
                panels[f"training success, gaps {bucket.span}"] = per
        if panels:
            made.append(plot_metric_curves(panels, out / f"curves-{name}.png", ylabel="success (EMA)",
                                           ylim=(0, 1), size=(300 * len(panels) + 100, 320)))
    if metrics_of is None or metrics_of not in groups:
        return made
    # thesis Fig. 36–37: value and entropy metrics of exp 5.3
    panels = {}
    for metric, title in (("reward", "mean batch reward"), ("v_target", "V′ (with entropy bonus)"),
                          ("v_target_no_entropy", "V′ without entropy"), ("policy_entropy", "policy entropy"),
                          ("alpha", "α")):
        per = {}
        for lb in groups[metrics_of][1]:
            cs = [tuple(r["metrics"][metric]) for r in runs if r["label"] == lb and metric in r["metrics"]]
            if cs:
                per[figure_label(lb)] = cs
        if per:
            panels[title] = per
    if panels:
        made.append(plot_metric_curves(panels, out / f"metrics-{metrics_of}.png",
                                       size=(260 * len(panels) + 100, 300)))
    return made


def _ranges(gaps: list[int]) -> str:
    """``[1, 2, 3, 7]`` → ``"1–3, 7"``."""
    spans: list[tuple[int, int]] = []
    for g in gaps:
        if spans and spans[-1][1] == g - 1:
            spans[-1] = (spans[-1][0], g)
        else:
            spans.append((g, g))
    return ", ".join(f"{a}" if a == b else f"{a}–{b}" for a, b in spans)


def run_rates(run: dict[str, Any], key: str = "final") -> RunRates:
    """One condensed run (an entry of :func:`condense`'s ``"runs"``) as a row of
    :func:`drystone.train.tables.bucket_table`: its ``key`` evaluation (``"final"``, or ``"before_rl"``
    for the cloned policy at episode 0)."""
    rates = {policy: {int(g): float(rate) for g, (rate, _) in per_gap.items()}
             for policy, per_gap in run[key].items()}
    return RunRates(run["label"], run["env_steps"], run["wall_s"], rates)


def write_tables(data: dict[str, Any], path: Path) -> Path:
    """A Markdown file (written atomically) with the per-bucket success table
    (:func:`drystone.train.tables.bucket_table`) of every run, of the cloned policies before RL, and the
    demonstrations' table."""
    labels = sorted({r["label"] for r in data["runs"]})
    text = ["<!-- written by drystone.train.report; do not edit -->",
            f"Machine: {data['machine']}.", "", ("Final evaluation (greedy: 1 episode per gap; stochastic: "
            "the behaviour policy), mean over seeds (min–max):"), "",
            bucket_table([run_rates(r) for r in data["runs"]], labels)]
    cloned = [r for r in data["runs"] if r["before_rl"]]
    if cloned:
        text += ["", "The cloned policies before any reinforcement learning (episode 0):", "",
                 bucket_table([run_rates(r, "before_rl") for r in cloned], sorted({r["label"] for r in cloned}))]
    demo = [r for r in data["runs"] if r.get("demo_gaps")]
    if demo:
        text += ["", "Demonstrations (the planner's gaps within `demo_budget`; cloning's accuracy on them):", "",
                 "| run | seed | gaps planned | transitions | cloning accuracy |", "|---|---:|---|---:|---:|"]
        for r in sorted(demo, key=lambda r: (r["label"], r["seed"])):
            gaps = _ranges(r["demo_gaps"])
            pre = r.get("pretrain") or {}
            acc = f"{100 * float(pre['accuracy']):.0f} %" if pre.get("accuracy") else "—"
            text.append(f"| {r['label']} | {r['seed']} | {gaps} | {pre.get('demonstrations', '—')} | {acc} |")
    return write_atomic(path, "\n".join(text) + "\n")


__all__ = ["bucket_curves", "condense", "counts", "draw", "figure_label", "run_rates", "thesis_groups", "write_tables"]
