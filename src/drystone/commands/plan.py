"""``drystone plan``: plan a bridge with the exact simulator (:func:`drystone.plan.plan_gap`) and write
it as an episode; many gaps at once with :func:`drystone.scale.plan_gaps`."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from drystone.commands.outputs import prepare_output
from drystone.commands.perturb_args import add_perturbation_options, perturbation_from
from drystone.commands.render_args import add_render_options, render_options_from

PLAN_HELP = """\
Plan a bridge across a gap by searching with the exact simulator (beam search and MCTS, see
docs/results.md), verify it by replaying it, and write it as a drystone.episode/1 file.

The setup is one of the environments' named setups (quick, exp5.1, exp5.2, exp5.3); the gap must be in
its range.  --mode last places every block against the last one (the thesis's macro-action), --mode
any against any ground or block.  Exit status 0 when a plan was found and replays to a success, 1 when
none was found within the budget (the reason is printed), 2 for bad arguments.

--guide CHECKPOINT plans with MCTS guided by a trained learner (drystone train, centralized, same
setup and mode): the policy weights the exploration of each node's children and drives the rollouts;
--guide-value replaces the rollouts by the critic's value (AlphaZero-style, docs/algorithms.md);
--guide-rank lets the policy order each node's candidates (the search expands the policy's best two
instead of the heuristic's best six).

--algorithm NAME chooses the search: portfolio (default: beam searches with several heuristics, then
MCTS), beam, mcts, or any search registered with drystone.plan.register_search.

Many gaps at once: --gaps LIST (N, LO-HI or a comma-separated mix) plans each gap with --budget seconds
and writes OUT/gapN.json for every plan found (-o is then a folder); --ray plans one gap per Ray task
(a local Ray with all cores, or a cluster with --address; pip install 'drystone[ray]').  The plans are
the same with and without --ray (the search is deterministic for a seed while it ends within its
budget).  Exit status 0 when every gap has a plan, 1 when some has none.

--lp-budget N stops the search after N LP solves instead of --budget seconds (the planner makes
about 1 500 a second on one core of a 2-core x86 machine): the plan then depends only on the task,
N, the seed and the search, not on the machine's speed or load; --budget beside it adds a time limit.

  drystone plan --gap 10 -o out/bridge.json
  drystone plan --gap 8 --guide runs/exp5.3-sac-cpu-seed0/checkpoint.pt -o out/guided.json
  drystone plan --gaps 1-19 -o out/plans --ray --budget 120
  drystone plan --gap 12 --lp-budget 20000 -o out/bridge12.json
"""


def _cmd_plan_gaps(args: argparse.Namespace) -> int:
    from drystone.scale import RayNotInstalled, plan_gaps
    from drystone.train.experiments import parse_seeds

    def fail(msg: str) -> int:
        print(f"drystone plan: {msg}", file=sys.stderr)
        return 2

    if args.gif or args.html:
        return fail("--gif and --html go with --gap (one plan); with --gaps render OUT/gapN.json afterwards")
    if args.guide is not None or args.guide_value:
        return fail("--guide goes with --gap (one plan)")
    try:
        gaps = parse_seeds(args.gaps)
    except ValueError:
        return fail(f"--gaps {args.gaps!r}: write N, LO-HI or a comma-separated list (e.g. 1-19 or 3,5,8-10)")
    problem = prepare_output(args.output, folder=True)
    if problem:
        return fail(f"with --gaps, -o is a folder: {problem}")
    try:
        results = plan_gaps(args.setup, gaps, args.mode, args.budget, args.seed, args.algorithm,
                            out_dir=args.output, use_ray=args.ray, address=args.address, temp_dir=args.ray_temp,
                            lp_budget=args.lp_budget)
    except (ValueError, RayNotInstalled) as exc:
        return fail(str(exc))
    except OSError as exc:
        return fail(f"cannot write to {args.output}: {exc.strerror or exc}")
    for r in results:
        if r.found:
            print(f"gap {r.gap} ({r.setup}, {r.mode}): {r.n_blocks} blocks, {r.nodes} nodes, {r.lp_solves} LP "
                  f"solves, {r.seconds:.2f} s -> {args.output / f'gap{r.gap}.json'}")
        else:
            print(f"gap {r.gap} ({r.setup}, {r.mode}): {r.message}")
    missing = [r.gap for r in results if not r.found]
    print(f"{len(results) - len(missing)} of {len(results)} gaps planned" + (f"; none for {missing}" if missing else ""))
    return 1 if missing else 0


def cmd_plan(args: argparse.Namespace) -> int:
    """``drystone plan``: plan one gap (``--gap``) or several (``--gaps``); returns the exit status
    (:data:`PLAN_HELP`)."""
    from drystone.plan.registry import SEARCHES

    if args.algorithm not in SEARCHES:
        print(f"drystone plan: --algorithm {args.algorithm}: unknown search; choose one of {', '.join(SEARCHES)}",
              file=sys.stderr)
        return 2
    if args.gaps is not None and args.gap is not None:
        print("drystone plan: give --gap N (one plan) or --gaps LIST (several), not both", file=sys.stderr)
        return 2
    if args.lp_budget is not None and args.lp_budget <= 0:
        print(f"drystone plan: --lp-budget must be a positive number of LP solves, got {args.lp_budget}",
              file=sys.stderr)
        return 2
    if args.budget is None:
        from drystone.plan.planner import time_limit

        args.budget = time_limit(60.0, args.lp_budget)
    elif not math.isfinite(args.budget) or args.budget <= 0:
        print("drystone plan: --budget must be a positive number of seconds", file=sys.stderr)
        return 2
    if args.gaps is not None:
        return _cmd_plan_gaps(args)
    if args.gap is None:
        print("drystone plan: give --gap N (one plan) or --gaps LIST (several)", file=sys.stderr)
        return 2
    if args.ray or args.address or args.ray_temp:
        print("drystone plan: --ray, --address and --ray-temp go with --gaps", file=sys.stderr)
        return 2
    from drystone.envs.registration import make_config
    from drystone.game.replay import replay
    from drystone.plan.planner import budget_text, plan_gap
    from drystone.sim.episode_file import write_episode
    from drystone.tasks.layouts import gap_range, make_gap

    try:
        cfg = make_config(args.setup)
    except KeyError as exc:
        print(f"drystone plan: {exc.args[0]}", file=sys.stderr)
        return 2
    lo, hi = gap_range(cfg.layout) or (None, None)
    if lo is None or hi is None or not lo <= args.gap <= hi:
        print(f"drystone plan: --gap must be in {lo}..{hi} for setup {args.setup}", file=sys.stderr)
        return 2
    try:
        opts = render_options_from(args)
    except ValueError as exc:
        print(f"drystone plan: {exc}", file=sys.stderr)
        return 2
    # every output is checked (and its folder created) before the search spends its budget
    for opt, path, suffix in (("-o", args.output, ".json"), ("--gif", args.gif, ".gif"),
                              ("--html", args.html, ".html")):
        if path is None:
            continue
        if path.suffix.lower() != suffix:
            print(f"drystone plan: {opt} needs a file name ending in {suffix}, got {path}", file=sys.stderr)
            return 2
        problem = prepare_output(path)
        if problem:
            print(f"drystone plan: {opt} {path}: {problem}", file=sys.stderr)
            return 2
    try:
        perturbation = perturbation_from(args)
    except ValueError as exc:
        print(f"drystone plan: {exc}", file=sys.stderr)
        return 2
    if (perturbation.acts or perturbation.physical) and not args.closed_loop:
        print("drystone plan: the perturbation options go with --closed-loop (execute the plan and replan)",
              file=sys.stderr)
        return 2
    if args.closed_loop:
        if args.guide is not None:
            print("drystone plan: --closed-loop plans with the search, not --guide", file=sys.stderr)
            return 2
        return _closed_loop(args, cfg, perturbation, opts)
    hooks: dict[str, Any] = {}
    algorithm = args.algorithm
    if args.guide is not None:
        try:
            from drystone.train.guide import load_guide

            guide = load_guide(args.guide, task=make_gap(cfg.layout, args.gap))
        except ImportError as exc:
            extra = "graph" if (exc.name or "").startswith("torch_geometric") else "learn"
            print(f"drystone plan: --guide needs {exc.name}, which is not installed: pip install 'drystone[{extra}]'",
                  file=sys.stderr)
            return 2
        except (OSError, ValueError) as exc:
            print(f"drystone plan: --guide {args.guide}: {exc}", file=sys.stderr)
            return 2
        if guide.policy.cfg.setup != args.setup or guide.policy.env.config.mode != args.mode:
            print(f"drystone plan: --guide {args.guide} was trained on setup {guide.policy.cfg.setup} "
                  f"({guide.policy.env.config.mode} support), not {args.setup} ({args.mode})", file=sys.stderr)
            return 2
        hooks = {"prior": guide.prior, "rollout_policy": True}
        if args.guide_value:
            hooks["value"] = guide.value
        if args.guide_rank:
            hooks["rank"] = guide.rank
        algorithm = "mcts"
    elif args.guide_value or args.guide_rank:
        print("drystone plan: --guide-value and --guide-rank go with --guide CHECKPOINT", file=sys.stderr)
        return 2
    result = plan_gap(args.setup, args.gap, args.mode, args.budget, args.seed, algorithm, **hooks,
                      lp_budget=args.lp_budget)
    if result.episode is None:
        print(
            f"no plan within {budget_text(args.budget, args.lp_budget)}: {result.nodes} nodes, "
            f"{result.lp_solves} LP solves; "
            f"closest approach d* = {result.best_dstar:.2f}, "
            f"largest robot force needed {result.max_robot_force:.1f}",
            file=sys.stderr,
        )
        return 1
    rep = replay(result.episode)
    if rep.outcome.value != "success":  # pragma: no cover - the planner only returns verified plans
        print("drystone plan: internal error: the plan does not replay to a success", file=sys.stderr)
        return 1
    try:
        out = write_episode(result.episode, args.output)
    except OSError as exc:
        print(f"drystone plan: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(
        f"gap {args.gap} ({args.setup}, {args.mode}): {result.n_blocks} blocks, {result.nodes} nodes, "
        f"{result.lp_solves} LP solves, {result.seconds:.2f} s -> {out}"
    )
    for extra in (args.gif, args.html):
        if extra:
            from drystone.render import save_animation

            try:
                path = save_animation(rep, extra, opts, fps=args.fps)
            except (OSError, ValueError) as exc:
                print(f"drystone plan: cannot write {extra}: {exc}", file=sys.stderr)
                return 2
            print(f"animation: {path}")
    return 0


def _closed_loop(args: argparse.Namespace, cfg: Any, perturbation: Any, opts: Any) -> int:
    """``--closed-loop``: execute the plan in the environment under the perturbation, replanning from
    the state reached whenever an action was replaced; write the executed episode."""
    from drystone.envs.central import AssemblyEnv
    from drystone.game.perturb import recorded_episode
    from drystone.game.replay import replay
    from drystone.plan.closed_loop import closed_loop
    from drystone.sim.episode_file import write_episode
    from drystone.tasks.layouts import make_gap

    try:
        env = AssemblyEnv(cfg.with_(mode=args.mode, layout=perturbation.layout(cfg.layout)))
    except ValueError as exc:
        print(f"drystone plan: {exc}", file=sys.stderr)
        return 2
    index = 1000 * args.gap
    r = closed_loop(env, make_gap(env.config.layout, args.gap), perturbation, index, args.budget, args.seed,
                    args.algorithm, lp_budget=args.lp_budget)
    outcome = "success" if r.success else "failure"
    line = (f"gap {args.gap} ({args.setup}, {args.mode}) closed loop, {perturbation.label()}: {outcome} "
            f"({r.event}) after {r.length} actions, {r.replaced} replaced, {r.plans} plan(s), {r.lp_solves} LP "
            f"solves, {r.seconds:.2f} s planning")
    if not r.steps:
        print(line, file=sys.stderr)
        return 1
    episode = recorded_episode(env.action_set, r.steps, perturbation, index, outcome, "planner (closed loop)")
    try:
        out = write_episode(episode, args.output)
    except OSError as exc:
        print(f"drystone plan: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"{line} -> {out}")
    for extra in (args.gif, args.html):
        if extra:
            from drystone.render import save_animation

            try:
                print(f"animation: {save_animation(replay(episode, strict=False), extra, opts, fps=args.fps)}")
            except (OSError, ValueError) as exc:
                print(f"drystone plan: cannot write {extra}: {exc}", file=sys.stderr)
                return 2
    return 0 if r.success else 1


def add_commands(subparsers: Any) -> None:
    """Register ``plan`` on the ``drystone`` parser's subcommands (an ``argparse`` subparsers object)."""
    p = subparsers.add_parser(
        "plan", help="plan a bridge with the exact simulator and write it as an episode",
        description=PLAN_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--gap", type=int, help="gap to bridge, in side lengths")
    p.add_argument("--gaps", metavar="LIST", help="several gaps (1-19, 3,5,8-10): -o is then a folder")
    p.add_argument("--setup", default="exp5.3", help="named setup: quick, exp5.1, exp5.2, exp5.3 (default exp5.3)")
    p.add_argument("--mode", choices=("last", "any"), default="last", help="support: the last block (default) or any element")
    p.add_argument("--budget", type=float, default=None,
                   help="seconds for the whole search (default 60; with --lp-budget, no time limit)")
    p.add_argument("--lp-budget", type=int, default=None, metavar="N",
                   help="stop the search after N LP solves (with --gaps: per gap; with --closed-loop: per "
                        "call): the plan is then the same on any machine however fast or loaded")
    p.add_argument("--seed", type=int, default=0, help="seed (the search is deterministic for a seed)")
    p.add_argument("--algorithm", default="portfolio", metavar="NAME",
                   help="a registered search: portfolio (default), beam, mcts, or one added with "
                        "drystone.plan.register_search")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="episode file to write (JSON); with --gaps a folder for gapN.json")
    p.add_argument("--ray", action="store_true", help="with --gaps: one Ray task per gap")
    p.add_argument("--address", metavar="ADDR", help="with --ray: a Ray cluster's address (e.g. auto)")
    p.add_argument("--ray-temp", metavar="DIR", help="with --ray: Ray's temporary folder for a local Ray (short)")
    p.add_argument("--guide", type=Path, metavar="CHECKPOINT",
                   help="MCTS guided by a trained centralized learner of the same setup: its policy as "
                        "prior and in the rollouts (needs torch)")
    p.add_argument("--guide-value", action="store_true",
                   help="with --guide: the learner's critic evaluates new leaves instead of rollouts")
    p.add_argument("--guide-rank", action="store_true",
                   help="with --guide: the policy orders each node's candidates and the search expands its "
                        "best two (a strong policy, e.g. expert iteration's, with --guide-value: 7-70x fewer "
                        "LP solves than the heuristic MCTS on exp 5.3 gaps 10-19)")
    p.add_argument("--gif", type=Path, help="also write an animated GIF")
    p.add_argument("--html", type=Path, help="also write a self-contained HTML animation")
    loop = p.add_argument_group(
        "closed loop (robustness, docs/robustness.md): execute the plan in the environment under a "
        "perturbation and replan from the state reached whenever an action was replaced")
    loop.add_argument("--closed-loop", action="store_true",
                      help="execute and replan (--budget per planner call); -o gets the executed episode")
    add_perturbation_options(loop)
    pictures = p.add_argument_group("pictures (--gif, --html; the same options as drystone render)")
    add_render_options(pictures, size=(960, 540), forces=True)
    p.set_defaults(func=cmd_plan)


__all__ = ["PLAN_HELP", "add_commands", "cmd_plan"]
