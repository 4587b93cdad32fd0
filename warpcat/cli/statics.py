"""``warpcat statics CASE``: the static equilibrium of a case, its dropper lengths and (``--json``) the
static heights."""
from __future__ import annotations

import json
import numpy as np

from warpcat.cli.common import add_case, add_overwrite, case_from_args, output_file, positive
from warpcat.io.atomic import atomic_write_text


def cmd_statics(args) -> int:
    import warpcat

    case = case_from_args(args, **{"scenario.element_length_m": positive("--element-length", args.element_length)})
    json_path = output_file(args, "json")  # refused or unwritable: before the solve
    st = warpcat.statics(case)
    mid = case.catenary.spans // 2
    m = st.mesh
    several = m.n_contact_wires > 1
    wire = _middle_wire(case, st, mid) if several else 0
    held, node = m.held_contact_nodes(wire)  # the droppers that hold this wire, at its node (a yoke: its clamp)
    keep = np.asarray(m.dropper_span)[held] == mid
    rows, node = held[keep], node[keep]
    length, force, zd = st.dropper_lengths_m, st.dropper_forces_N, st.design_height_at_droppers_m
    print(f"{case.name}: static equilibrium, {st.mesh.n_nodes} nodes, residual {st.residual_N:.2e} N, "
          f"{st.newton_iterations} Newton iterations")
    where = f"span {mid + 1} (middle{f', contact wire {wire}' if several else ''}):"
    print(f"{where} dropper  x [m]   length [m]  force [N]  contact z [mm]  design z [mm]")
    for i, n in zip(rows, node):
        k = int(m.dropper_index[i])
        x = m.node_x_m[n]
        print(f"{k + 1:>{len(where) + 11 if several else 27}d} {x:7.2f} {length[i]:11.4f} {force[i]:10.2f}"
              f" {st.X_m[n, 2] * 1e3:14.3f} {zd[i] * 1e3:14.3f}")
    all_held, all_nodes = m.held_contact_nodes()
    err = np.abs(st.X_m[all_nodes, 2] - zd[all_held]).max()
    real = st.realisation
    if real is not None and real.changes_as_built:
        irr = case.catenary.irregularity
        slack = int(np.sum(st.dropper_forces_N <= 0.0))
        rms = np.sqrt(np.mean(real.dropper_dL0_m ** 2))
        arm = np.abs(st.steady_arm_load_N).max() if len(st.steady_arm_load_N) else 0.0
        print(f"line as built (seed {irr.seed}): dropper-length errors rms {rms * 1e3:.2f} mm, "
              f"steady-arm loads {arm:.1f} N at most, {slack} dropper(s) slack")
        print(f"largest contact-wire height departure from the form-found target at the droppers: {err * 1e3:.4f} mm")
    else:
        print(f"largest contact-wire height error at the droppers: {err * 1e3:.4f} mm")
    table = clearances = None
    if several:
        from warpcat.wires import dropper_table, overlap_clearances

        table, clearances = dropper_table(case, st), overlap_clearances(case, st)
        print(_table_text(table))
        for c in clearances:
            print(f"overlap {c['overlap']} (spans {c['first_span']}-{c['last_span']}, hand-over in span "
                  f"{c['hand_over_span']}): the out-of-running contact wire at least {c['min_clearance_mm']:.1f} mm "
                  f"above the running one outside the hand-over span (x = {c['x_m']:.2f} m, section "
                  f"{c['running_section']} running)")
    if json_path is not None:
        heights = {k: v for k, v in st.static_heights_m.items() if k != "stitch_wire"}
        rows = st.dropper_rows()

        def per_row(values) -> list:  # one list per (wire, span) row, as dropper_rows lists them
            return [np.asarray(values)[r].tolist() for _, _, r in rows]

        doc = dict(
            case=case.name, element_length_m=st.mesh.element_length_m, residual_N=st.residual_N,
            dropper_rows=[{"wire": w, "span": s + 1} for w, s, _ in rows],
            dropper_lengths_m=per_row(st.dropper_lengths_m), dropper_unstretched_m=per_row(st.dropper_unstretched_m),
            dropper_forces_N=per_row(st.dropper_forces_N),
            contact_height_at_droppers_m=per_row(st.contact_height_at_droppers_m),
            design_height_at_droppers_m=per_row(st.design_height_at_droppers_m),
            classical_dropper_lengths_m=per_row(st.classical.dropper_length_m),
            messenger_support_reaction_N=st.messenger_support_reaction_N.tolist(),
            static_heights_m={k: {"x_m": v[0].tolist(), "z_m": v[1].tolist()} for k, v in heights.items()},
        )
        if several:
            from warpcat.wires import contact_wire_heights, wire_sections

            sections = wire_sections(st)
            doc["wires"] = table
            doc["contact_wire_heights_m"] = [
                {"wire": k, "section": int(sections[k]) + 1, "x_m": x.tolist(), "z_m": zz.tolist()}
                for k, (x, zz) in enumerate(contact_wire_heights(st))]
            doc["overlap_clearances"] = clearances
        atomic_write_text(json_path, json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    return 0


def _middle_wire(case, st, span: int) -> int:
    """The contact wire whose droppers of ``span`` (from 0) the middle-span table lists: the first for which
    it is an ordinary span, else the first with droppers there."""
    from warpcat.wires import span_roles, wire_sections

    m = st.mesh
    sections = wire_sections(st)
    there = [k for k in range(m.n_contact_wires) if np.any(m.dropper_span[m.held_contact_nodes(k)[0]] == span)]
    ordinary = [k for k in there if span_roles(case.catenary, int(sections[k])).get(span) == "ordinary"]
    return (ordinary or there or [0])[0]


#: the columns of the per-wire table: (key of :func:`warpcat.wires.dropper_table`, heading, width, format)
_TABLE = (("wire", "wire", 4, "d"), ("section", "section", 7, "d"), ("span", "span", 4, "d"),
          ("role", "role", -9, "s"), ("droppers", "droppers", 8, "d"), ("length_min_m", "length min [m]", 14, ".4f"),
          ("length_max_m", "length max [m]", 14, ".4f"), ("max_height_error_mm", "|z - design| max [mm]", 21, ".4f"))


def _table_text(table: list[dict]) -> str:
    """The per-wire table: one line per (contact wire, span of its section)."""
    def cell(text, width):
        return text.ljust(-width) if width < 0 else text.rjust(width)

    lines = ["per contact wire and span:",
             "  ".join(cell(h, w) for _, h, w, _ in _TABLE)]
    lines += ["  ".join(cell(format(r[k], f) if r[k] is not None else "-", w)
                        for k, _, w, f in _TABLE) for r in table]
    return "\n".join(lines)


def add_parser(sub) -> None:
    """Register the ``statics`` subcommand on the argparse subparsers ``sub``."""
    s = sub.add_parser("statics", help="static equilibrium and dropper lengths of a case")
    add_case(s)
    s.add_argument("--json", help="write dropper lengths and static heights to this JSON file")
    s.add_argument("--element-length", type=float, help="wire element length [m]")
    add_overwrite(s, "the --json file")
    s.set_defaults(func=cmd_statics)
