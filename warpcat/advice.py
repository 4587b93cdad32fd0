"""Warnings, not refusals, for a run that is legal but probably not meant (``warpcat run`` and ``plot``
print them on stderr before the simulation):

* a speed above :data:`HIGH_SPEED_RATIO` of the contact wire's wave speed 3.6 sqrt(T/rho): the
  contact degrades as v/c approaches 1 (at or above 1 the run is refused);
* a contact stiffness ``scenario.contact_stiffness_N_per_m`` above :data:`STIFFNESS_RATIO` times the
  line's own stiffness at mid-span, 1 / static elasticity (:func:`warpcat.elasticity.static_elasticity`):
  the penalty spring then sets the time step and the force's noise, not the line. The threshold is 100,
  not 10: the EN 50318 reference model's 50 kN/m is already 15-20 times the stiffness of the shipped
  lines (0.29-0.39 mm/N at mid-span), and that is the standard's own choice;
* a run whose dynamics will take more than :data:`LONG_RUN_S` on the chosen device, estimated as
  steps x nodes / :data:`CPU_NODE_STEPS_PER_S` on the CPU (halved for float64) or steps x
  :data:`GPU_STEP_S` for one run on a GPU (the rates measured in docs/performance.md: the chain
  layout at 3.9e8 node-steps/s on one core of the developer machine, float64 2.3 times slower; one run
  on an H100 at about 10 us per step, latency-bound for a line of a few thousand nodes).
"""
from __future__ import annotations

__all__ = ["run_warnings", "estimated_run_s", "HIGH_SPEED_RATIO", "STIFFNESS_RATIO", "CPU_NODE_STEPS_PER_S",
           "FLOAT64_SLOWDOWN", "GPU_STEP_S", "LONG_RUN_S"]

#: v/c above which a warning is given
HIGH_SPEED_RATIO = 0.7
#: contact stiffness / the line's mid-span stiffness above which a warning is given
STIFFNESS_RATIO = 100.0
#: the CPU's rate, float32 chain layout, one core [node-steps/s] (docs/performance.md, "CPU")
CPU_NODE_STEPS_PER_S = 3.9e8
#: float64 against float32 on the CPU (docs/performance.md: 19.95 against 8.84 us per step)
FLOAT64_SLOWDOWN = 2.3
#: the GPU's time per step of one run [s] (docs/performance.md: 1.28 s for 128 k steps on an H100)
GPU_STEP_S = 1.0e-5
#: an estimated dynamics time above which a warning is given [s]
LONG_RUN_S = 3600.0


def estimated_run_s(n_steps: int, n_nodes: int, device: str, precision: str = "float32") -> float:
    """The dynamics' wall time [s] of one run, from the measured rates above (an estimate: a loaded or
    slower machine takes longer)."""
    if str(device).startswith("cuda"):
        return n_steps * GPU_STEP_S
    slow = FLOAT64_SLOWDOWN if precision == "float64" else 1.0
    return n_steps * n_nodes * slow / CPU_NODE_STEPS_PER_S


def _duration(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def run_warnings(case, speed_kmh: float, device: str = "cpu") -> list[str]:
    """The warnings of one run of ``case`` at ``speed_kmh`` on ``device`` (the statics are solved, as
    the run will; ``[]`` when none applies). Each names the key or option, the value and the threshold."""
    from warpcat.elasticity import static_elasticity
    from warpcat.model.system import build_system, line_statics
    from warpcat.spec.checks import wave_speed_kmh

    out = []
    c = wave_speed_kmh(case.catenary.contact_wire)
    if speed_kmh / c > HIGH_SPEED_RATIO:
        out.append(f"speed {speed_kmh:g} km/h is {speed_kmh / c:.2f} of the contact wire's wave speed {c:.1f} km/h "
                   f"(above {HIGH_SPEED_RATIO:g}): legal, but the contact degrades towards the wave speed")
    st = line_statics(case)
    el = static_elasticity(case, st)
    k_line = 1e3 / el.midspan_mm_per_N  # [N/m]
    kc = float(case.scenario.contact_stiffness_N_per_m)
    if kc > STIFFNESS_RATIO * k_line:
        out.append(f"scenario.contact_stiffness_N_per_m = {kc:g} is {kc / k_line:.0f} times the line's stiffness at "
                   f"mid-span ({k_line:.0f} N/m, elasticity {el.midspan_mm_per_N:.3f} mm/N; more than "
                   f"{STIFFNESS_RATIO:g} times): the contact spring, not the line, then sets the force")
    run_case = case.with_overrides({"scenario.speed_kmh": float(speed_kmh)}) \
        if speed_kmh != case.scenario.speed_kmh else case
    system = build_system(run_case, statics=st)
    seconds = estimated_run_s(system.n_steps, st.mesh.n_nodes, device, case.scenario.precision)
    if seconds > LONG_RUN_S:
        out.append(f"this run will take about {_duration(seconds)} on {device} ({system.n_steps} steps x "
                   f"{st.mesh.n_nodes} nodes; estimate from the rates of docs/performance.md): a coarser "
                   "scenario.element_length_m, fewer spans or a GPU (--device cuda:0) is quicker")
    return out
