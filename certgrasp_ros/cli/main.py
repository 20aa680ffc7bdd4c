"""Entry point of `certgrasp`: finds the verb modules and turns user mistakes into one line.

Each verb is a module in this package with a docstring (its help), `add_arguments(parser)`
and `main(args) -> int`. Errors are mapped to exit codes in one place: InputError -> 2,
NotCertifiedError -> 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import sys

import certgrasp_ros.cli as _cli_pkg
from certgrasp_ros.errors import InputError, NotCertifiedError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse prints usage + message; keep one line
        self.exit(2, f"certgrasp: error: {message}{_attach_hint(message)}\n")


def _attach_hint(message: str) -> str:
    """argparse reads `--q0 -0.003,...` as two options (a value starting with '-' that is
    not a plain number); the value must be attached with '=' instead: say so."""
    match = re.match(r"argument (--[\w-]+)(?:/[^:]*)?: expected one argument", message)
    if not match:
        return ""
    option = match.group(1)
    argv = sys.argv[1:] if _ARGV is None else _ARGV
    for given, value in zip(argv, argv[1:], strict=False):
        if given == option and re.match(r"-\.?\d", value):
            return f" (a value starting with '-' must be attached: {option}={value})"
    return ""


_ARGV: list[str] | None = None  # the argv `main` parses (None: sys.argv)


def _verbs() -> dict[str, object]:
    verbs = {}
    for info in pkgutil.iter_modules(_cli_pkg.__path__):
        if info.name.startswith("_") or info.name == "main":
            continue
        module = importlib.import_module(f"{_cli_pkg.__name__}.{info.name}")
        if hasattr(module, "add_arguments") and hasattr(module, "main"):
            verbs[info.name] = module
    return verbs


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="certgrasp", description="Certified grasp planning for a dual-arm YuMi.")
    sub = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    sub.required = True
    for name, module in sorted(_verbs().items()):
        doc = (module.__doc__ or "").strip().splitlines()
        verb_parser = sub.add_parser(name, help=doc[0] if doc else "", description=module.__doc__)
        module.add_arguments(verb_parser)
        verb_parser.set_defaults(_verb=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    global _ARGV
    _ARGV = None if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    try:
        return int(args._verb.main(args))
    except InputError as exc:
        print(f"certgrasp {args.verb}: error: {exc}", file=sys.stderr)
        return 2
    except NotCertifiedError as exc:
        print(f"certgrasp {args.verb}: not certified: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `certgrasp verify ... | head`: the reader left, nothing to say
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's flush at exit must not fail again
        return 141


if __name__ == "__main__":
    sys.exit(main())
