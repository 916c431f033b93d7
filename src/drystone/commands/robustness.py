"""``drystone robustness``: sweep a perturbation over levels for several agents (learners' checkpoints
over seeds, and the closed-loop planner), then write a table and a plot (:mod:`drystone.train.robustness`)."""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from typing import Any

ROBUSTNESS_HELP = """\
Sweep one perturbation over levels for several agents and tabulate their success (docs/robustness.md).

--agent NAME=RUN[,RUN...]  a learner: its runs (checkpoints or run directories, one per training seed);
                           repeatable.  --planner adds the closed-loop planner (plans, executes, and
                           replans whenever an action was replaced; --planner-budget seconds per call,
                           or --planner-lp N LP solves per call: then the same on any machine).
--kind K --levels L        the perturbation and its levels:
                             forced        the first K actions are random feasible ones (levels 0,1,2,3)
                             noise         each later action random with probability ε (0,0.05,0.1,0.2)
                             robot_force   the robots' force bound F (e.g. 1000,20,10,5)
                             robot_torque  a torque bound M the robots may apply (e.g. 0,5,20)
                             friction      the blocks' μ (e.g. 0.7,0.6,0.5)
Every agent plays --episodes greedy episodes per gap and level; episode i of gap g meets the same random
replacements for every agent (common random numbers), so differences are the agents'.

Writes OUT/results.json (after every cell, atomically: a stopped sweep continues where it stopped when
run again with the same options), OUT/robustness.md (success per gap bucket, mean and min–max over the
runs) and OUT/robustness.png (success over the gaps against the level, one line per agent), and the
failed episodes as drystone.episode/1 files in OUT/episodes/KIND-LEVEL/ (--record none|failures|all;
drystone render draws them).  --report-only redraws the table and plot from results.json.

  drystone robustness --agent exit=runs/exit/exp5.3-exit/seed0,runs/exit/exp5.3-exit/seed1 --planner \\
      --kind noise --levels 0,0.05,0.1,0.2 --gaps 1-10 --episodes 10 --out out/robust-noise
"""


def _agents(args: argparse.Namespace) -> list[Any]:
    from drystone.train.robustness import Agent

    out = []
    for text in args.agent:
        name, sep, runs = text.partition("=")
        if not sep or not name or not runs:
            raise ValueError(f"--agent {text!r}: write NAME=RUN[,RUN...] (checkpoints or run directories)")
        paths = tuple(r for r in runs.split(",") if r)
        missing = [p for p in paths if not Path(p).exists()]
        if missing:
            raise ValueError(f"--agent {name}: {missing[0]} does not exist")
        out.append(Agent(name, paths))
    if args.planner:
        out.append(Agent("planner (closed loop)", planner=True))
    names = [a.name for a in out]
    if len(set(names)) != len(names):
        raise ValueError("two agents have the same name")
    return out


def cmd_robustness(args: argparse.Namespace) -> int:
    """``drystone robustness``: returns the exit status (0; 2 bad arguments; 130 stopped)."""

    def fail(msg: str) -> int:
        print(f"drystone robustness: {msg}", file=sys.stderr)
        return 2

    from drystone.commands.outputs import prepare_output

    out = Path(args.out)
    if (problem := prepare_output(out, folder=True)) is not None:
        return fail(f"--out {out}: {problem}")
    if args.report_only:
        path = out / "results.json"
        if not path.exists():
            return fail(f"{path} does not exist: run the sweep first")
        doc = json.loads(path.read_text(encoding="utf-8"))
        return _report(doc, out)
    try:
        import torch  # noqa: F401
    except ImportError:
        if args.agent:
            return fail("learners need torch: pip install 'drystone[learn]'")
    from drystone.train.experiments import parse_seeds
    from drystone.train.robustness import KINDS, level_perturbation, sweep

    try:
        agents = _agents(args)
        if not agents:
            return fail("give at least one --agent NAME=RUN[,RUN...] or --planner")
        if args.kind not in KINDS:
            return fail(f"--kind {args.kind}: choose one of {', '.join(KINDS)}")
        levels = [float(v) for v in args.levels.split(",")]
        for v in levels:
            level_perturbation(args.kind, v, args.seed)
    except ValueError as exc:
        return fail(str(exc).replace("could not convert string to float", "--levels: not a number"))
    gaps = None
    if args.gaps:
        try:
            gaps = parse_seeds(args.gaps)
        except ValueError:
            return fail(f"--gaps {args.gaps!r}: write N, LO-HI or a comma-separated list")
    if args.planner_lp is not None and args.planner_lp <= 0:
        return fail(f"--planner-lp must be a positive number of LP solves, got {args.planner_lp}")
    if args.planner_budget is None:
        from drystone.plan.planner import time_limit

        args.planner_budget = time_limit(10.0, args.planner_lp)
    if args.episodes < 1 or not args.planner_budget > 0:
        return fail("--episodes must be >= 1 and --planner-budget > 0")
    stop = {"now": False}

    def on_sigint(signum: int, frame: Any) -> None:
        sys.stderr.write("\ndrystone robustness: stopping after this cell (run again to continue)\n")
        stop["now"] = True
        signal.signal(signal.SIGINT, signal.default_int_handler)

    def on_cell(agent: str, run: str, level: float, cell: Any) -> None:
        sys.stderr.write(f"{args.kind}={level:g} {agent} {Path(run).name}: {100 * cell.mean:.0f} % over "
                         f"{len(cell.success)} gaps ({cell.seconds:.1f} s)\n")

    previous = signal.getsignal(signal.SIGINT)
    try:
        signal.signal(signal.SIGINT, on_sigint)
    except ValueError:
        previous = None
    try:
        doc = sweep(agents, args.kind, levels, out, setup=args.setup, gaps=gaps, episodes=args.episodes,
                    seed=args.seed, planner_budget=args.planner_budget, record=args.record, on_cell=on_cell,
                    should_stop=lambda: stop["now"], planner_lp=args.planner_lp)
    except (ValueError, FileNotFoundError) as exc:
        return fail(str(exc))
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    status = _report(doc, out)
    return 130 if stop["now"] else status


def _report(doc: dict[str, Any], out: Path) -> int:
    from drystone.sim.atomic import write_atomic
    from drystone.train.robustness import plot, table

    text = table(doc)
    md = write_atomic(out / "robustness.md", f"# Robustness: {doc['label']}\n\n{doc['setup']}, gaps "
                      f"{doc['gaps'][0]}–{doc['gaps'][-1]}, {doc['episodes']} greedy episodes per gap and "
                      f"level, perturbation seed {doc['seed']}.\n\n{text}")
    png = plot(doc, out / "robustness.png")
    sys.stdout.write(text)
    sys.stdout.write(f"wrote {md} and {png}\n")
    return 0


def add_commands(subparsers: Any) -> None:
    """Register ``robustness`` on the ``drystone`` parser's subcommands."""
    p = subparsers.add_parser("robustness", help="sweep a perturbation over levels for learners and the planner",
                              description=ROBUSTNESS_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agent", action="append", default=[], metavar="NAME=RUN[,RUN...]",
                   help="a learner and its runs (one per seed); repeatable")
    p.add_argument("--planner", action="store_true", help="add the closed-loop planner")
    p.add_argument("--kind", default="noise", help="forced, noise, robot_force, robot_torque or friction")
    p.add_argument("--levels", default="0,0.05,0.1,0.2", help="comma-separated levels (default 0,0.05,0.1,0.2)")
    p.add_argument("--setup", help="the planner's setup (default the first checkpoint's)")
    p.add_argument("--gaps", metavar="LIST", help="gaps (default all of the setup)")
    p.add_argument("--episodes", type=int, default=10, help="greedy episodes per gap and level (default 10)")
    p.add_argument("--seed", type=int, default=0, help="perturbation seed (default 0)")
    p.add_argument("--planner-budget", type=float, default=None,
                   help="seconds per planner call (default 10; with --planner-lp, no time limit)")
    p.add_argument("--planner-lp", type=int, default=None, metavar="N",
                   help="LP solves per planner call: the planner's cells are then the same on any machine")
    p.add_argument("--record", choices=("none", "failures", "all"), default="failures",
                   help="episodes written to OUT/episodes/ (default the failures)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="results folder")
    p.add_argument("--report-only", action="store_true", help="table and plot from OUT/results.json only")
    p.set_defaults(func=cmd_robustness)


__all__ = ["ROBUSTNESS_HELP", "add_commands", "cmd_robustness"]
