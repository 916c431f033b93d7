"""The perturbation options shared by ``drystone eval``, ``drystone plan`` and ``drystone robustness``
(:class:`drystone.game.perturb.Perturbation`).  Nothing heavy is imported here."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from drystone.game.perturb import Perturbation


def add_perturbation_options(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """Add ``--forced K``, ``--prefix A,B,..``, ``--noise EPS``, ``--robot-force F``, ``--robot-torque M``,
    ``--friction MU`` and ``--perturb-seed S``."""
    parser.add_argument("--forced", type=int, default=0, metavar="K",
                        help="forced start: the first K actions are random feasible ones (no collision, inside "
                             "the grid), then the agent takes over")
    parser.add_argument("--prefix", metavar="A,B,...",
                        help="forced start from these flat actions (instead of random ones)")
    parser.add_argument("--noise", type=float, default=0.0, metavar="EPS",
                        help="each later action is replaced by a random feasible one with probability EPS")
    parser.add_argument("--robot-force", type=float, metavar="F",
                        help="weaker (or stronger) robots: the bound on |Fx| and |Fy| (setups: 1000)")
    parser.add_argument("--robot-torque", type=float, metavar="M",
                        help="robots that can apply a torque up to M (setups: 0; the thesis's prototype, A.1)")
    parser.add_argument("--friction", type=float, metavar="MU", help="the blocks' friction coefficient")
    parser.add_argument("--perturb-seed", type=int, default=0, metavar="S",
                        help="seed of the random replacements (default 0; episode i of gap g always meets the "
                             "same ones)")


def perturbation_from(args: argparse.Namespace) -> Perturbation:
    """The :class:`~drystone.game.perturb.Perturbation` of parsed arguments.

    Raises:
        ValueError: a bad value, with a one-line message naming the option.
    """
    from drystone.game.perturb import Perturbation

    prefix: tuple[int, ...] = ()
    if args.prefix:
        try:
            prefix = tuple(int(a) for a in str(args.prefix).split(","))
        except ValueError:
            raise ValueError(f"--prefix {args.prefix}: write flat action indices separated by commas") from None
    try:
        return Perturbation(forced=args.forced, prefix=prefix, noise=args.noise, robot_force=args.robot_force,
                            robot_torque=args.robot_torque, friction=args.friction, seed=args.perturb_seed)
    except ValueError as exc:
        text = str(exc)
        for field, opt in (("forced", "--forced"), ("prefix", "--prefix"), ("noise", "--noise"),
                           ("robot_force", "--robot-force"), ("robot_torque", "--robot-torque"),
                           ("friction", "--friction"), ("seed", "--perturb-seed")):
            if text.startswith(field):
                text = opt + text[len(field):]
                break
        raise ValueError(text) from None


__all__ = ["add_perturbation_options", "perturbation_from"]
