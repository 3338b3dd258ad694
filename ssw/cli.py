"""``ssw`` command line: ``ssw <command> ...``.

Each command lives in ``ssw.commands.<module>`` with ``add_arguments(parser)`` and
``run(args) -> int``; modules are imported only when their command runs, so ``ssw scene``
never pays for torch or pybullet. Errors from bad input become one line on stderr and a
non-zero exit (set ``SSW_DEBUG=1`` for the traceback).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys

#: command name -> (module under ssw.commands, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "scene": ("scene", "generate, validate and summarise Scene files"),
    "simulate": ("simulate", "generate a scenario, simulate its crowd and print a summary"),
    "train": ("train", "train the ego / social DDPG policies or CADRL"),
    "eval": ("eval", "evaluate policies and baselines on the paper's suites; write a report"),
    "render": ("render", "render episodes to images or videos"),
    "export": ("export", "export a policy's actor to TorchScript / ONNX"),
}


def _load(name: str):
    return importlib.import_module(f"ssw.commands.{COMMANDS[name][0]}")


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ssw", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = next((a for a in argv if a in COMMANDS), None)
    for name, (_, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if name == wanted:  # only import the module of the command being run
            _load(name).add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not args.command:
        parser.print_help()
        return 2
    try:
        return int(_load(args.command).run(args) or 0)
    except KeyboardInterrupt:
        print("ssw: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, KeyError, RuntimeError) as e:
        if os.environ.get("SSW_DEBUG"):
            raise
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"ssw {args.command}: error: {msg}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
