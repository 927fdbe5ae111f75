"""The ``graingrasp`` command line: one entry point, one subcommand module per topic."""

from __future__ import annotations

import argparse
import re
import sys

from model.errors import GrainGraspError

from . import bench, data, evaluate, grasp, hand, health, serve, train, worker


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="graingrasp", description="GrainGrasp: dexterous grasps for point clouds")
    sub = ap.add_subparsers(dest="command", required=True)
    hand.register(sub)
    grasp.register(sub)
    evaluate.register(sub)
    bench.register(sub)
    data.register(sub)
    train.register(sub)
    serve.register(sub)
    worker.register(sub)
    health.register(sub)
    return ap


#: A value that starts with a minus: one number or a comma-separated vector ("-0.13,0.19,0.47").
NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d)[\d.eE+-]*(,[+-]?(\d|\.\d)[\d.eE+-]*)*$")


def value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string, in ``parser`` and its subcommands, that takes exactly one value."""
    found: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= value_options(sub)
        elif action.option_strings and action.nargs is None:
            found.update(action.option_strings)
    return found


def join_negative_values(argv: list[str], options: set[str]) -> list[str]:
    """``--camera -0.13,0.19,0.47`` -> ``--camera=-0.13,0.19,0.47``: argparse reads a separate value
    that starts with a minus as an option of its own ("expected one argument")."""
    out: list[str] = []
    for token in argv:
        if out and out[-1] in options and NEGATIVE_VALUE.match(token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(join_negative_values(argv, value_options(parser)))
    try:
        return int(args.func(args) or 0)
    except GrainGraspError as exc:
        print(f"graingrasp: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
