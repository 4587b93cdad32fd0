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
    print(f"{case.name}: static equilibrium, {st.mesh.n_nodes} nodes, residual {st.residual_N:.2e} N, "
          f"{st.newton_iterations} Newton iterations")
    print(f"span {mid + 1} (middle): dropper  x [m]   length [m]  force [N]  contact z [mm]  design z [mm]")
    for k in range(st.dropper_lengths_m.shape[1]):
        x = case.catenary.support_x_m[mid] + case.catenary.droppers.positions_m[k]
        print(f"{k + 1:>27d} {x:7.2f} {st.dropper_lengths_m[mid, k]:11.4f} {st.dropper_forces_N[mid, k]:10.2f}"
              f" {st.contact_height_at_droppers_m[mid, k] * 1e3:14.3f}"
              f" {st.design_height_at_droppers_m[mid, k] * 1e3:14.3f}")
    err = np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m).max()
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
    if json_path is not None:
        heights = {k: v for k, v in st.static_heights_m.items() if k != "stitch_wire"}
        doc = dict(
            case=case.name, element_length_m=st.mesh.element_length_m, residual_N=st.residual_N,
            dropper_lengths_m=st.dropper_lengths_m.tolist(), dropper_unstretched_m=st.dropper_unstretched_m.tolist(),
            dropper_forces_N=st.dropper_forces_N.tolist(),
            contact_height_at_droppers_m=st.contact_height_at_droppers_m.tolist(),
            design_height_at_droppers_m=st.design_height_at_droppers_m.tolist(),
            classical_dropper_lengths_m=st.classical.dropper_length_m.reshape(st.dropper_lengths_m.shape).tolist(),
            messenger_support_reaction_N=st.messenger_support_reaction_N.tolist(),
            static_heights_m={k: {"x_m": v[0].tolist(), "z_m": v[1].tolist()} for k, v in heights.items()},
        )
        atomic_write_text(json_path, json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    return 0


def add_parser(sub) -> None:
    """Register the ``statics`` subcommand on the argparse subparsers ``sub``."""
    s = sub.add_parser("statics", help="static equilibrium and dropper lengths of a case")
    add_case(s)
    s.add_argument("--json", help="write dropper lengths and static heights to this JSON file")
    s.add_argument("--element-length", type=float, help="wire element length [m]")
    add_overwrite(s, "the --json file")
    s.set_defaults(func=cmd_statics)
