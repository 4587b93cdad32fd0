"""What several subcommands share: their common arguments, the progress line on stderr and the
translation of a library function's argument errors into the names of the command-line flags."""
from __future__ import annotations

import re
import sys
import time
from contextlib import contextmanager

from warpcat.engine import SOLVERS
from warpcat.errors import InputError

#: the ``file`` of an :class:`InputError` about a command-line argument
COMMAND_LINE = "<command line>"


def add_case(p) -> None:
    """The positional ``case`` of the commands that simulate or solve one case."""
    p.add_argument("case", help="shipped case name or TOML file")


def add_device(p) -> None:
    p.add_argument("--device", default="cpu", help='"cpu" or "cuda:N"')


def add_simulation(p, out_help: str, element_length_help: str) -> None:
    """The first arguments of the commands that simulate one case (``run``, ``plot``): CASE,
    ``--speed``, ``--out`` (required), ``--device`` and ``--element-length``."""
    add_case(p)
    p.add_argument("--speed", type=float, help="train speed [km/h] (default: the case's)")
    p.add_argument("--out", required=True, help=out_help)
    add_device(p)
    p.add_argument("--element-length", type=float, help=element_length_help)


def add_solver(p) -> None:
    p.add_argument("--solver", choices=SOLVERS, default="explicit",
                   help="explicit (the Warp engine, default) or newmark (implicit reference solver, CPU)")


@contextmanager
def flags_for(**flags):
    """Re-raise an :class:`InputError` of a library function about its argument ``name`` (file
    ``<api>``) as one about the command-line flag ``flags[name]`` (file ``<command line>``), e.g.
    ``with flags_for(out_dir="--out"): make_report(...)``; other errors pass unchanged. Where the
    text names another argument as ``name=value (--flag)`` (``resume=True (--resume)``), it says
    ``--flag`` instead."""
    try:
        yield
    except InputError as e:
        if e.file != "<api>" or e.field not in flags:
            raise
        allowed = re.sub(r"\b[a-z_]+=[^\s()]+ \((--[a-z-]+)\)", r"\1", e.allowed)
        raise InputError(COMMAND_LINE, flags[e.field], e.value, allowed) from None


def progress_printer(label: str):
    """A progress callback ``report(done, total)`` printing one line on stderr at most once a second.
    A new run (done falling back) restarts the clock, so that the ETA is that of the current run."""
    state = dict(start=time.perf_counter(), last=0.0, done=0, run=1)

    def report(done: int, total: int) -> None:
        now = time.perf_counter()
        if done < state["done"]:
            state.update(start=now, run=state["run"] + 1)
        state["done"] = done
        if now - state["last"] < 1.0 and done < total:
            return
        state["last"] = now
        el = now - state["start"]
        eta = el / done * (total - done) if done else float("nan")
        run = f" (run {state['run']})" if state["run"] > 1 else ""
        print(f"\r{label}{run}: {100 * done / total:5.1f} % of {total} steps, {el:6.1f} s, ETA {eta:6.1f} s",
              end="" if done < total else "\n", file=sys.stderr, flush=True)

    return report
