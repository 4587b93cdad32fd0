"""``warpcat show CASE``: the resolved case (every value, defaults marked) and the quantities a
designer checks first: wave speeds, v/c at the case's speeds and at the run's speed, the static
elasticity at mid-span and at a support, and the stable time step. No simulation: the statics only
(about a second for a few kilometres of line)."""
from __future__ import annotations

import json

from warpcat.advice import HIGH_SPEED_RATIO  # a speed above it: legal, but the contact degrades
from warpcat.cli.common import add_case, add_overwrite, case_and_overrides, output_file
from warpcat.io.atomic import atomic_write_text
from warpcat.io.jsonsafe import json_safe


def derived_quantities(case) -> dict:
    """Wave speeds [km/h], v/c at every speed, static elasticity [mm/N] (linear, 100 N) and the stable
    time step [s] of ``case`` (SI units, JSON-ready)."""
    from warpcat.elasticity import static_elasticity
    from warpcat.model.system import build_system, line_statics
    from warpcat.spec.checks import wave_speed_kmh

    cat = case.catenary
    waves = {name: wave_speed_kmh(getattr(cat, name)) for name in ("contact_wire", "messenger_wire", "stitch_wire")
             if getattr(cat, name) is not None}
    c = waves["contact_wire"]
    speeds = [("case.speeds_kmh", v) for v in case.speeds_kmh] + [("scenario.speed_kmh", case.scenario.speed_kmh)]
    ratios = [dict(source=src, speed_kmh=v, v_over_c=v / c, uplift_force_N=case.pantograph.uplift_force_N(v))
              for src, v in speeds]
    st = line_statics(case)
    el = static_elasticity(case, st)
    system = build_system(case, statics=st)
    return dict(
        wave_speed_kmh=waves, speeds=ratios,
        elasticity=dict(force_N=el.force_N, method=el.method, span=el.span, midspan_x_m=el.midspan_x_m,
                        midspan_mm_per_N=el.midspan_mm_per_N, support=el.support, support_x_m=el.support_x_m,
                        support_mm_per_N=el.support_mm_per_N,
                        uniformity_percent=_uniformity(el.midspan_mm_per_N, el.support_mm_per_N)),
        dt_stable_s=system.dt_stable_s, dt_s=system.dt_s, element_length_m=case.scenario.element_length_m,
        nodes=st.mesh.n_nodes, statics_residual_N=st.residual_N,
    )


def _uniformity(e_mid, e_sup):
    """The degree of non-uniformity of the elasticity, 100 (e_max - e_min) / (e_max + e_min) [%]."""
    if e_sup is None:
        return None
    hi, lo = max(e_mid, e_sup), min(e_mid, e_sup)
    return 100.0 * (hi - lo) / (hi + lo)


def format_derived(d: dict) -> str:
    """The derived quantities as text lines."""
    lines = ["derived quantities:"]
    for name, c in d["wave_speed_kmh"].items():
        lines.append(f"  wave speed 3.6 sqrt(T/rho), {name.replace('_', ' ')}: {c:.1f} km/h")
    for s in d["speeds"]:
        mark = ""
        if s["v_over_c"] >= 1:
            mark = "  REFUSED when run: at or above the contact wire's wave speed"
        elif s["v_over_c"] > HIGH_SPEED_RATIO:
            mark = f"  (above {HIGH_SPEED_RATIO:g} of the wave speed: legal, but the contact degrades)"
        lines.append(f"  {s['source']:<18s} {s['speed_kmh']:7.1f} km/h: v/c = {s['v_over_c']:.3f}, "
                     f"uplift force {s['uplift_force_N']:.1f} N{mark}")
    e = d["elasticity"]
    lines.append(f"  static elasticity ({e['method']}, {e['force_N']:g} N upwards on the contact wire): "
                 f"mid-span of span {e['span']} (x = {e['midspan_x_m']:.2f} m) {e['midspan_mm_per_N']:.3f} mm/N")
    if e["support_mm_per_N"] is not None:
        lines.append(f"  {'':<18s} at support {e['support']} (x = {e['support_x_m']:.2f} m) "
                     f"{e['support_mm_per_N']:.3f} mm/N; non-uniformity {e['uniformity_percent']:.1f} %")
    lines.append(f"  stable time step {d['dt_stable_s']:.3g} s (time step of a run {d['dt_s']:.3g} s; "
                 f"{d['nodes']} nodes, elements of {d['element_length_m']:g} m)")
    return "\n".join(lines)


def cmd_show(args) -> int:
    from warpcat.spec.resolved import resolved_toml, resolved_values

    case, over = case_and_overrides(args, **{"scenario.speed_kmh": args.speed})
    json_path = output_file(args, "json")
    rows = resolved_values(case, over)
    derived = derived_quantities(case)
    print(f"# {case.name} ({case.source}): the resolved case; '# default' marks a value the file does not give")
    print(resolved_toml(rows))
    print(format_derived(derived))
    if json_path is not None:
        doc = dict(case=case.name, source=case.source,
                   values={r.path: dict(value=r.value, origin=r.origin) for r in rows if r.section_used},
                   derived=derived)
        atomic_write_text(json_path, json.dumps(json_safe(doc), indent=1))
        print(f"wrote {args.json}")
    return 0


def add_parser(sub) -> None:
    """Register the ``show`` subcommand on the argparse subparsers ``sub``."""
    s = sub.add_parser("show", help="the resolved case (defaults marked) and its wave speeds, v/c, static "
                                    "elasticity and stable time step; no simulation")
    add_case(s)
    s.add_argument("--speed", type=float, help="the run's speed [km/h] (default: the case's scenario.speed_kmh)")
    s.add_argument("--json", help="also write the resolved values and the derived quantities to this JSON file")
    add_overwrite(s, "the --json file")
    s.set_defaults(func=cmd_show)
