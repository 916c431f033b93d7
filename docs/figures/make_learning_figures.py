"""Tables and figures of the learning section of docs/results.md, from the training logs.

    python docs/figures/make_learning_figures.py --root runs/learning   # read the runs, redraw everything
    python docs/figures/make_learning_figures.py                        # redraw from docs/figures/learning-data.json

With ``--root`` the run directories (``ROOT/LABEL/seedN``, written by ``run_learning.py`` or
``drystone sweep``) are read and condensed into ``learning-data.json`` (final evaluations per gap and
down-sampled curves, a few hundred kB, committed), which every figure and table is drawn from, so a
clean clone redraws them without the runs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "learning-data.json"
CURVE_POINTS = 120
METRICS = ("reward", "v_target", "v_target_no_entropy", "policy_entropy", "alpha", "q_0", "value")


def _downsample(xs: list[float], ys: list[float], n: int = CURVE_POINTS) -> tuple[list[float], list[float]]:
    if len(xs) <= n:
        return xs, ys
    step = len(xs) / n
    idx = sorted({min(len(xs) - 1, int(i * step)) for i in range(n)} | {len(xs) - 1})
    return [xs[i] for i in idx], [ys[i] for i in idx]


def condense(root: Path) -> dict:
    """Every run below ``root``: final per-gap success (greedy and stochastic), curves, metrics."""
    from drystone.train.experiments import collect
    from drystone.train.records import read_csv

    runs = []
    for r in collect(root):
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
        first = {}
        for e in evals:  # the cloned policy, before reinforcement learning (demos=bc/both)
            if e["episode"] == "0" and e["gaps"].isdigit():
                first.setdefault(e["policy"], {})[e["gaps"]] = [float(e["success_rate"]), int(e["episodes"])]
        cfg = json.loads((r.out_dir / "config.json").read_text())
        runs.append({"label": r.label, "preset": r.preset, "seed": r.seed, "finished": r.finished,
                     "episodes": r.episodes, "env_steps": r.env_steps, "wall_s": r.wall_s,
                     "setup": cfg["setup"], "algo": cfg["algo"], "encoder": cfg["encoder"],
                     "training": cfg["training"], "final": final, "before_rl": first,
                     "pretrain": pre, "curves": curves, "metrics": metrics})
    import platform

    return {"machine": f"{os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}",
            "runs": runs}


def counts(runs: list[dict], policy: str, key: str = "final") -> dict[int, tuple[int, int]]:
    """Gap → (successes, episodes) summed over runs (success rate × episodes per run)."""
    out: dict[int, list[int]] = {}
    for r in runs:
        for g, (rate, n) in r[key].get(policy, {}).items():
            c = out.setdefault(int(g), [0, 0])
            c[0] += round(rate * n)
            c[1] += int(n)
    return {g: (a, b) for g, (a, b) in out.items()}


BUCKETS = ((1, 4), (5, 7), (8, 10), (11, 19))


def table(runs: list[dict], labels: list[str], key: str = "final") -> str:
    """Markdown: per label, greedy and stochastic success per bucket (mean over seeds, min–max)."""
    head = ("| run | seeds | env steps | train min | greedy " + " | greedy ".join(f"{a}–{b}" for a, b in BUCKETS)
            + " | stoch. " + " | stoch. ".join(f"{a}–{b}" for a, b in BUCKETS) + " |")
    lines = [head, "|---|---:|---:|---:|" + "---:|" * (2 * len(BUCKETS))]
    for label in labels:
        mine = [r for r in runs if r["label"] == label]
        if not mine:
            continue
        cells = []
        for policy in ("greedy", "stochastic"):
            for lo, hi in BUCKETS:
                per_seed = []
                for r in mine:
                    vals = [rate for g, (rate, _) in r[key].get(policy, {}).items() if lo <= int(g) <= hi]
                    if vals:
                        per_seed.append(sum(vals) / len(vals))
                if not per_seed:
                    cells.append("—")
                else:
                    m = 100 * sum(per_seed) / len(per_seed)
                    spread = f" ({100 * min(per_seed):.0f}–{100 * max(per_seed):.0f})" if len(per_seed) > 1 else ""
                    cells.append(f"{m:.0f} %{spread}")
        steps = sum(r["env_steps"] for r in mine) / len(mine)
        wall = sum(r["wall_s"] for r in mine) / len(mine) / 60
        lines.append(f"| {label} | {len(mine)} | {steps:.0f} | {wall:.1f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def bucket_curves(run: dict, lo: int, hi: int) -> tuple[list[float], list[float]] | None:
    """Mean training-success EMA of the gaps in ``[lo, hi]`` against environment steps."""
    members = [v for g, v in run["curves"].items() if lo <= int(g) <= hi]
    if not members:
        return None
    xs = members[0][0]
    ys = [sum(m[1][i] for m in members) / len(members) for i in range(len(xs))]
    return xs, ys


def draw(data: dict, out: Path) -> list[Path]:
    """Every figure, into ``out``; returns their paths."""
    from drystone.render.plots import plot_metric_curves, plot_success_by_gap

    runs = data["runs"]
    made: list[Path] = []

    def labels_with(prefix: str) -> list[str]:
        return sorted({r["label"] for r in runs if r["label"].startswith(prefix)})

    def short(label: str) -> str:
        return label.removeprefix("exp5.1-").removeprefix("exp5.2-").removeprefix("exp5.3-").replace("-cpu", "")

    groups = {
        "learning-exp51.png": ("exp 5.1 (20×15, μ 0.5, gaps 1–10): encoders, final greedy policy",
                               ["exp5.1-od-cpu", "exp5.1-oi-cpu", "exp5.1-gnn-cpu"]),
        "learning-exp52.png": ("exp 5.2 (15×15, hexagons, any support, gaps 1–7): final greedy policy",
                               ["exp5.2-central-cpu", "exp5.2-decentral-cpu"]),
        "learning-exp53.png": ("exp 5.3 (30×20, μ 0.7, gaps 1–19): final greedy policy",
                               ["exp5.3-sac-cpu", "exp5.3-a2c-cpu"]),
        "learning-demos.png": ("exp 5.3 SAC with planner demonstrations: final greedy policy",
                               ["exp5.3-sac-cpu", *labels_with("exp5.3-sac-cpu+")]),
    }
    for name, (title, labels) in groups.items():
        results = {short(lb): counts([r for r in runs if r["label"] == lb], "greedy") for lb in labels
                   if any(r["label"] == lb for r in runs)}
        if results:
            made.append(plot_success_by_gap(results, out / name, title=title, size=(1000, 420)))
    # thesis Fig. 38 / 25-style curves: training success per bucket against steps
    for name, labels in (("learning-curves-exp51.png", groups["learning-exp51.png"][1]),
                         ("learning-curves-exp52.png", groups["learning-exp52.png"][1]),
                         ("learning-curves-exp53.png", groups["learning-exp53.png"][1]),
                         ("learning-curves-demos.png", groups["learning-demos.png"][1])):
        panels: dict[str, dict[str, list]] = {}
        for lo, hi in BUCKETS:
            per: dict[str, list] = {}
            for lb in labels:
                cs = [c for r in runs if r["label"] == lb if (c := bucket_curves(r, lo, hi)) is not None]
                if cs:
                    per[short(lb)] = cs
            if per:
                panels[f"training success, gaps {lo}–{hi}"] = per
        if panels:
            made.append(plot_metric_curves(panels, out / name, ylabel="success (EMA)", ylim=(0, 1),
                                           size=(300 * len(panels) + 100, 320)))
    # thesis Fig. 36–37: value and entropy metrics of exp 5.3
    panels = {}
    for metric, title in (("reward", "mean batch reward"), ("v_target", "V′ (with entropy bonus)"),
                          ("v_target_no_entropy", "V′ without entropy"), ("policy_entropy", "policy entropy"),
                          ("alpha", "α")):
        per = {}
        for lb in groups["learning-exp53.png"][1]:
            cs = [tuple(r["metrics"][metric]) for r in runs if r["label"] == lb and metric in r["metrics"]]
            if cs:
                per[short(lb)] = cs
        if per:
            panels[title] = per
    if panels:
        made.append(plot_metric_curves(panels, out / "learning-metrics-exp53.png", size=(260 * len(panels) + 100, 300)))
    return made


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", help="directory of the runs (omit: redraw from learning-data.json)")
    ap.add_argument("--out", default=str(HERE), help="figure directory (default docs/figures)")
    ap.add_argument("--data", default=str(DATA), help="condensed data file (default docs/figures/learning-data.json)")
    args = ap.parse_args()
    data_path = Path(args.data)
    if args.root:
        data = condense(Path(args.root))
        tmp = data_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(data, separators=(",", ":")) + "\n")
        tmp.replace(data_path)
    else:
        if not data_path.exists():
            sys.stderr.write(f"make_learning_figures: no {data_path}; run with --root RUNS first\n")
            return 2
        data = json.loads(data_path.read_text())
    out = Path(args.out)
    for p in draw(data, out):
        print(p)
    labels = sorted({r["label"] for r in data["runs"]})
    md = out / "learning-tables.md"
    text = ["<!-- written by docs/figures/make_learning_figures.py; do not edit -->",
            f"Machine: {data['machine']}.", "", "Final evaluation (greedy: 1 episode per gap; stochastic: "
            "the behaviour policy, 5 episodes per gap), mean over seeds (min–max):", "", table(data["runs"], labels)]
    cloned = [r for r in data["runs"] if r["before_rl"]]
    if cloned:
        text += ["", "The cloned policies before any reinforcement learning (episode 0):", "",
                 table(cloned, sorted({r["label"] for r in cloned}), key="before_rl")]
    md.write_text("\n".join(text) + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
