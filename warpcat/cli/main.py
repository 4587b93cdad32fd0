"""The ``warpcat`` command: the parser of every subcommand (:func:`build_parser`) and :func:`main`,
which runs one and turns its errors into a message on stderr and an exit code."""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings

import numpy as np

import warpcat.cli.bench as bench
import warpcat.cli.cases as cases
import warpcat.cli.compare as compare
import warpcat.cli.optimize as optimize
import warpcat.cli.plot as plot
import warpcat.cli.report as report
import warpcat.cli.run as run
import warpcat.cli.schema as schema
import warpcat.cli.show as show
import warpcat.cli.statics as statics
import warpcat.cli.sweep as sweep
import warpcat.cli.validate as validate
import warpcat.cli.verify as verify
from warpcat.cli.common import flags_for
from warpcat.errors import InputError, WarpcatError

#: the subcommands' modules, in the order of ``warpcat --help``
COMMANDS = (statics, run, show, schema, verify, validate, cases, bench, plot, compare, sweep, optimize, report)
#: the arguments of the library's functions that the commands take as flags of the same name
ENGINE_FLAGS = ("device", "layout", "solver")
#: the environment variable that shows tracebacks of unexpected errors, and its allowed values
ENV_DEBUG = "WARPCAT_DEBUG"
DEBUG_VALUES = ("", "0", "1")


def check_environment(environ=None) -> None:
    """InputError (exit code 2) for a ``WARPCAT_*`` variable whose value is not one of the allowed ones:
    ``WARPCAT_DEBUG`` (0 or 1) and the layouts' ``WARPCAT_CPU_THREADS``, ``WARPCAT_BLOCK_DIM`` and
    ``WARPCAT_BLOCK_FAST_MATH`` (:meth:`warpcat.engine.LayoutOptions.from_environment`), before any work."""
    from warpcat.engine.options import LayoutOptions

    env = os.environ if environ is None else environ
    if env.get(ENV_DEBUG, "") not in DEBUG_VALUES:
        raise InputError("<environment>", ENV_DEBUG, env[ENV_DEBUG], "1 (tracebacks of unexpected errors) or 0")
    LayoutOptions.from_environment(env)


def _debug() -> bool:
    return os.environ.get(ENV_DEBUG, "") == "1"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="warpcat", description="Pantograph-catenary simulation on NVIDIA Warp.")
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv=None) -> int:
    """Run a command; returns the exit code: 0 ok, 1 a failed run or check (or a file that could not be
    written), 2 bad input (one line naming the file, the field, the value and what is allowed), 130
    interrupted (Ctrl-C or SIGTERM). Errors are one line on stderr, no traceback; ``WARPCAT_DEBUG=1``
    re-raises unexpected exceptions to show theirs."""
    from warpcat.errors import terminate_as_interrupt

    def _one_line(text) -> str:  # TOML errors and values may hold line breaks
        return " ".join(str(text).split())

    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "speed", None) is not None and not (np.isfinite(args.speed) and args.speed > 0):
        print(f"error: --speed = {args.speed!r}: a speed > 0 km/h", file=sys.stderr)
        return 2
    previous = None
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        previous = signal.signal(signal.SIGTERM, terminate_as_interrupt)  # SIGTERM as Ctrl-C: clean up, 130
    try:
        return _dispatch(args, _one_line)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _dispatch(args, _one_line) -> int:
    """Run the command of ``args``; its errors as a message on stderr and an exit code (see :func:`main`)."""
    from warpcat.errors import Interrupted, SimulationError, _os_error_text
    from warpcat.sweep.store import SweepDataWarning

    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, SweepDataWarning):  # one line, like the errors
            print(f"warning: {_one_line(message)}", file=sys.stderr)
        else:
            original(message, category, filename, lineno, file, line)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", SweepDataWarning)
            warnings.showwarning = show  # restored by catch_warnings
            check_environment()
            # the engine's argument errors (file "<api>") about the settings every command names alike
            with flags_for(**{k: f"--{k}" for k in ENGINE_FLAGS if hasattr(args, k)}):
                return args.func(args)
    except InputError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    except WarpcatError as e:
        text = _one_line(e)
        case = getattr(args, "case", None)
        if isinstance(e, SimulationError) and case and not text.startswith(str(case)):
            text = f"{case}: {text}"  # which file: the statics and the engine do not know it
        print(f"error: {text}", file=sys.stderr)
        return e.exit_code
    except Interrupted as e:
        print(_one_line(e), file=sys.stderr)
        return Interrupted.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return Interrupted.exit_code
    except MemoryError:
        if _debug():
            raise
        print("error: out of memory: the case or sweep is too large for this machine (fewer spans or variants, "
              "longer elements, smaller batches: [execution] max_batch_size)", file=sys.stderr)
        return 1
    except OSError as e:
        if _debug():
            raise
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"error: {where}{_one_line(_os_error_text(e))}", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 (a bug: one line instead of a traceback from deep inside)
        if _debug():
            raise
        print(f"error: internal error: {type(e).__name__}: {_one_line(e)} (a bug in warpcat: please report it; "
              "WARPCAT_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1

