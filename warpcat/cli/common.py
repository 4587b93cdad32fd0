"""What several subcommands share: their common arguments, the case with its command-line what-ifs
(``--set PATH=VALUE``, ``--spans N``), the progress line on stderr and the translation of a library
function's argument errors into the names of the command-line flags."""
from __future__ import annotations

import re
import sys
import time
import tomllib
from contextlib import contextmanager
from typing import Any, Optional

from warpcat.engine import SOLVERS
from warpcat.errors import InputError

#: the ``file`` of an :class:`InputError` about a command-line argument
COMMAND_LINE = "<command line>"


def add_case(p, help: str = "shipped case name or TOML file") -> None:
    """The positional ``case`` of the commands that simulate or solve one case, and its what-ifs
    ``--set PATH=VALUE`` (repeatable) and ``--spans N`` (read by :func:`case_from_args`)."""
    p.add_argument("case", help=help)
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="set",
                   help="set a case value by its dotted path, VALUE a TOML value (repeatable; the same checks as "
                        "the file): --set catenary.contact_wire.tension_N=22000 "
                        "--set 'catenary.droppers.positions_m=[4.5, 10.0]' (docs/case_reference.md)")
    p.add_argument("--spans", type=int, metavar="N",
                   help="number of spans, short for --set catenary.spans=N; an analysis window that does not fit "
                        "moves to the central spans (with a note)")


#: a ``--set`` VALUE that is not TOML but a bare word, taken as a string (``--set catenary.type=simple``)
_BARE_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-/]*")
_VALUE_HELP = ("a TOML value: a number (22000, 2.2e4), true or false, a list ([4.5, 10.0]) or a string "
               "(\"simple\", or a bare word such as simple)")


def parse_value(path: str, text: str) -> Any:
    """The value of ``--set PATH=TEXT``: TEXT read as a TOML value, or a bare word as a string;
    an :class:`InputError` naming ``--set PATH`` otherwise."""
    field = f"--set {path}"
    if not text.strip():
        raise InputError(COMMAND_LINE, field, text, f"empty value: give {_VALUE_HELP}")
    try:
        doc = tomllib.loads(f"value = {text}")
    except tomllib.TOMLDecodeError as error:
        if _BARE_WORD.fullmatch(text.strip()):
            return text.strip()
        raise InputError(COMMAND_LINE, field, text, f"not {_VALUE_HELP} ({error})") from None
    if set(doc) != {"value"}:
        raise InputError(COMMAND_LINE, field, text, f"one value: {_VALUE_HELP}")
    return doc["value"]


def parse_sets(items: list[str]) -> dict[str, Any]:
    """``["a.b=1", "c=[1, 2]"]`` as ``{"a.b": 1, "c": [1, 2]}``; an :class:`InputError` (field ``--set``)
    for an item without ``=`` or a path, or a path given twice. The paths are checked by the case."""
    out: dict[str, Any] = {}
    for item in items:
        path, sep, text = item.partition("=")
        path = path.strip()
        if not sep or not path:
            raise InputError(COMMAND_LINE, "--set", item,
                             "PATH=VALUE with PATH a dotted key path, e.g. --set catenary.contact_wire.tension_N=22000")
        if path in out:
            raise InputError(COMMAND_LINE, f"--set {path}", text, "given twice: set each path once")
        out[path] = parse_value(path, text)
    return out


def _central_window(first: int, last: int, spans: int) -> tuple[int, int]:
    """The analysis window [first, last] (1-based, inclusive) moved to the central spans of a line of
    ``spans`` spans: its width kept where the line leaves a span at each end, else narrowed to do so."""
    width = min(last - first + 1, max(1, spans - 2))
    start = (spans - width) // 2 + 1
    return start, start + width - 1


def case_from_args(args, **flag_overrides: Any):
    """The case of a command: ``args.case`` loaded, with ``--spans``, ``--set`` and the command's own
    flags (``flag_overrides``: dotted path -> value, None for a flag not given) applied at once and
    checked like the file. An error caused by them says which were given. ``--spans N`` moves an
    analysis window that does not fit in N spans (unless ``--set`` gives one) and says so on stderr."""
    return case_and_overrides(args, **flag_overrides)[0]


def case_and_overrides(args, **flag_overrides: Any):
    """:func:`case_from_args` and the overrides it applied (dotted path -> value)."""
    import warpcat

    case = warpcat.load_case(args.case)
    over = parse_sets(getattr(args, "set", None) or [])
    flags = {k: v for k, v in flag_overrides.items() if v is not None}
    for path in flags:
        if path in over:
            raise InputError(COMMAND_LINE, f"--set {path}", over[path], "also set by a flag of the command: give one")
    over.update(flags)
    spans: Optional[int] = getattr(args, "spans", None)
    if spans is not None:
        if spans < 1:
            raise InputError(COMMAND_LINE, "--spans", spans, "an integer >= 1 (the number of spans)")
        if "catenary.spans" in over:
            raise InputError(COMMAND_LINE, "--spans", spans, "not together with --set catenary.spans: give one")
        over["catenary.spans"] = spans
        first, last = over.get("evaluation.analysis_spans", case.evaluation.analysis_spans)
        if "evaluation.analysis_spans" not in over and last > spans:
            window = list(_central_window(first, last, spans))
            over["evaluation.analysis_spans"] = window
            print(f"note: --spans {spans}: evaluation.analysis_spans = [{first}, {last}] does not fit in {spans} "
                  f"spans; analysing the central spans {window} (choose with --set 'evaluation.analysis_spans="
                  "[FIRST, LAST]')", file=sys.stderr)
    if not over:
        return case, over
    try:
        return case.with_overrides(over), over
    except InputError as e:
        given = " ".join([f"--spans {spans}"] * (spans is not None) + [f"--set {s}" for s in args.set or []])
        if not given:
            raise
        raise InputError(f"{e.file} with {given}", e.field, e.value, e.allowed) from None


def add_overwrite(p, what: str = "the output") -> None:
    """``--overwrite``: replace an existing result (warpcat.io.outdir: without it, one is refused)."""
    p.add_argument("--overwrite", action="store_true",
                   help=f"replace {what} if it exists (without this flag an existing result is refused; files "
                        "that warpcat did not write are never deleted)")


def output_file(args, name: str = "json"):
    """The checked output file of ``--NAME`` (None when not given): refused when empty, a directory, or an
    existing file without ``--overwrite``; its directory writable (:func:`warpcat.io.outdir.check_output_file`)."""
    from warpcat.io.outdir import check_output_file

    value = getattr(args, name, None)
    if value is None:
        return None
    return check_output_file(value, getattr(args, "overwrite", False), f"--{name}", COMMAND_LINE)


def result_dir(args, own, what: str):
    """The checked result directory of ``--out`` (:class:`warpcat.io.outdir.ResultDir`)."""
    from warpcat.io.outdir import ResultDir

    return ResultDir(args.out, getattr(args, "overwrite", False), own, field="--out", file=COMMAND_LINE, what=what)


def positive(name: str, value, integer: bool = False):
    """``value`` of the flag ``name`` unless None: an InputError (exit 2) unless it is > 0 (and finite)."""
    import math

    if value is None:
        return None
    if not math.isfinite(value) or value <= 0:
        kind = "an integer >= 1" if integer else "a number > 0"
        raise InputError(COMMAND_LINE, name, value, kind)
    return value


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
