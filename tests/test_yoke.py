"""A twin contact wire on shared droppers with a yoke ([catenary.twin_contact_wire] droppers = "yoke"):
the case keys, the mesh, the statics (design heights, the equilibrium of every yoke, an exact tangent),
the yoke as a lever, and the limit of a stiff yoke: the single wire it replaces."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import warpcat
from tests.conftest import small_benchmark
from tests.test_contact_wires import halved_twin
from warpcat.cli.main import main
from warpcat.errors import InputError
from warpcat.model.classical import G
from warpcat.model.mesh import MESSENGER, YOKE, build_mesh
from warpcat.model.statics import all_forces, bar_forces, solve_statics
from warpcat.model.system import build_system

SHORT = {"catenary.spans": 3, "evaluation.analysis_spans": [2, 2], "scenario.element_length_m": 1.0,
         "catenary.twin_contact_wire.spacing_m": 0.1}
YOKE_KEYS = {"catenary.twin_contact_wire.droppers": "yoke"}


def own():
    """benchmark-55m on 3 spans (1 m elements) with a twin contact wire on its own droppers."""
    return warpcat.load_case("benchmark-55m").with_overrides(SHORT)


def yoked(case=None, **overrides):
    """``case`` (default :func:`own`) with its twin wires on shared droppers with a yoke."""
    return (case or own()).with_overrides({**YOKE_KEYS, **{k.replace("__", "."): v for k, v in overrides.items()}})


@pytest.fixture(scope="module")
def own_statics():
    return solve_statics(own())


@pytest.fixture(scope="module")
def yoke_statics():
    return solve_statics(yoked())


# --------------------------------------------------------------------------------------------- keys


def test_own_droppers_are_the_default():
    twin = own().catenary.twin_contact_wire
    assert twin.droppers == "own" and not twin.yoke
    assert yoked().catenary.twin_contact_wire.yoke


@pytest.mark.parametrize("key,value", [("droppers", "chain"), ("yoke_mass_kg", -1.0),
                                       ("yoke_stiffness_N_per_m", 0.0)])
def test_bad_yoke_values_name_the_field(key, value):
    with pytest.raises(InputError) as info:
        yoked(**{f"catenary__twin_contact_wire__{key}": value})
    assert f"catenary.twin_contact_wire.{key}" in str(info.value) and str(value) in str(info.value)


def test_a_yoke_needs_two_wires_apart():
    with pytest.raises(InputError) as info:
        yoked(catenary__twin_contact_wire__spacing_m=0.0)
    message = str(info.value)
    assert "catenary.twin_contact_wire.spacing_m" in message and "yoke" in message


# --------------------------------------------------------------------------------------------- mesh


def test_a_yoke_mesh_has_one_dropper_per_position_to_a_yoke_across_the_wires():
    cat_own, cat_yoke = own().catenary, yoked().catenary
    a, b = build_mesh(cat_own, 1.0), build_mesh(cat_yoke, 1.0)
    n_d = cat_own.spans * len(cat_own.droppers.positions_m)
    # the own-dropper mesh's nodes first, unchanged; then one middle node per yoke
    assert b.n_nodes == a.n_nodes + n_d
    assert np.array_equal(b.node_x_m[:a.n_nodes], a.node_x_m) and np.array_equal(b.node_y_m[:a.n_nodes], a.node_y_m)
    mids = np.nonzero(b.node_kind == YOKE)[0]
    assert np.array_equal(mids, a.n_nodes + np.arange(n_d))
    # one dropper per position, from the messenger to the yoke's middle; it holds both wires
    assert len(b.dropper_lower) == n_d and np.array_equal(b.dropper_lower, mids)
    assert np.array_equal(b.dropper_upper, a.dropper_upper[:n_d]) and (b.node_kind[b.dropper_upper] == MESSENGER).all()
    assert (b.dropper_wire == -1).all()
    clamps = b.dropper_yoke_clamps
    assert np.array_equal(clamps, np.stack([a.dropper_lower[:n_d], a.dropper_lower[n_d:]], axis=1))
    # every yoke a chain clamp - middle - clamp across the wires, its middle halfway between them
    yokes = [c for c, k in zip(b.chains, b.chain_kind) if k == YOKE]
    assert [list(c) for c in yokes] == [[c0, m, c1] for (c0, c1), m in zip(clamps, mids)]
    assert np.allclose(b.node_y_m[mids], b.node_y_m[clamps].mean(axis=1), rtol=0, atol=1e-15)
    assert np.allclose(b.node_x_m[clamps], b.node_x_m[mids][:, None], rtol=0, atol=1e-9)
    assert b.n_contact_wires == 2 and len(b.contact_chains) == 2
    # where the droppers hold each wire: at the yoke's clamp on it
    for w in range(2):
        dropper, node = b.held_contact_nodes(w)
        assert np.array_equal(dropper, np.arange(n_d)) and np.array_equal(node, clamps[:, w])


# --------------------------------------------------------------------------------------------- statics


def test_a_yoke_line_hangs_both_wires_at_their_design_heights(yoke_statics):
    st = yoke_statics
    design = st.design_height_at_droppers_m
    dropper, node = st.mesh.held_contact_nodes()
    assert len(node) == 2 * len(design)
    assert np.abs(st.X_m[node, 2] - design[dropper]).max() < 1e-4  # 0.1 mm, the statics check
    assert st.residual_N < 1e-3
    assert st.dropper_forces_N.shape == (3 * 9,) and (st.dropper_forces_N > 0).all()


def _vertical(st) -> np.ndarray:
    """The vertical component of every dropper's static tension [N]."""
    m = st.mesh
    d = st.X_m[m.dropper_upper] - st.X_m[m.dropper_lower]
    return st.dropper_forces_N * d[:, 2] / np.linalg.norm(d, axis=1)


def test_a_yoke_dropper_carries_both_wires_and_its_yoke():
    """Equilibrium: with the wires at the same design heights either way, a yoke's dropper lifts what the two
    own droppers of the same position lift, plus the yoke, less the lower halves and clamps of one dropper
    (form-finding driven to 1e-8 m so that its tolerance does not hide the balance)."""
    tight = dict(height_tol_m=1e-8, max_corrections=60)
    a, b = solve_statics(own(), **tight), solve_statics(yoked(), **tight)
    dr = own().catenary.droppers
    n = len(b.mesh.dropper_lower)
    La, Lb = a.dropper_lengths_m, b.dropper_lengths_m
    Va, Vb = _vertical(a), _vertical(b)
    yoke_mass = yoked().catenary.twin_contact_wire.yoke_mass_kg
    own_lower = 2 * dr.clamp_mass_contact_kg + dr.mass_per_length_kg_per_m * (La[:n] + La[n:]) / 2
    yoke_lower = yoke_mass + dr.clamp_mass_contact_kg + dr.mass_per_length_kg_per_m * Lb / 2
    assert np.abs(Vb - (Va[:n] + Va[n:] + G * (yoke_lower - own_lower))).max() < 0.01


def test_the_tangent_with_yokes_is_exact(yoke_statics):
    """Newton's tangent (bars and the yokes' bending) against central differences of the forces."""
    st = yoke_statics
    rng = np.random.default_rng(1)
    dX = rng.normal(size=st.X_m.shape) * 1e-6
    _, K = all_forces(st.X_m, st.bars, None, tangent=True)
    f_plus, _, _ = bar_forces(st.X_m + dX, st.bars)
    f_minus, _, _ = bar_forces(st.X_m - dX, st.bars)
    numeric = -(f_plus - f_minus).reshape(-1) / 2
    analytic = K @ dX.reshape(-1)
    assert np.abs(numeric - analytic).max() < 1e-6 * np.abs(analytic).max()
    # the yokes' bending is in it: without it the middle nodes would hang on the droppers alone
    assert st.bars.beam_nodes.shape == (27, 3)


def test_a_yoke_is_a_lever(yoke_statics, own_statics):
    """Lifting one wire at a yoke rolls the yoke: the dropper's force falls and the other wire, which
    carries half of it, sags. With own droppers the other wire does not sag there."""
    def other_wire_dz(st, node_a, node_b):
        _, K = all_forces(st.X_m, st.bars, None, tangent=True)
        free = ~st.fixed_static.reshape(-1)
        load = np.zeros(st.X_m.size)
        load[3 * node_a + 2] = 100.0
        du = np.zeros(st.X_m.size)
        du[free] = spla.spsolve(K[free][:, free].tocsc(), load[free])
        return du[3 * node_a + 2], du[3 * node_b + 2]

    d = 13  # a dropper near the middle of span 2
    a, b = yoke_statics.mesh.dropper_yoke_clamps[d]
    lifted, other = other_wire_dz(yoke_statics, a, b)
    assert lifted > 0 and other < -0.1 * lifted
    n = len(own_statics.mesh.dropper_lower) // 2
    a_own, b_own = own_statics.mesh.dropper_lower[d], own_statics.mesh.dropper_lower[n + d]
    lifted_own, other_own = other_wire_dz(own_statics, a_own, b_own)
    assert lifted_own > 0 and other_own > 0


def test_a_stiff_yoke_has_the_elasticity_of_the_single_wire():
    """Two half wires on a yoke 2 cm wide with the single wire's droppers have the single wire's static
    elasticity in the limit of a stiff yoke: the yoke's compliance (1/k) in series with the droppers'."""
    from warpcat.elasticity import static_elasticity

    single = small_benchmark(**{"scenario.element_length_m": 1.0})
    e0 = static_elasticity(single).midspan_mm_per_N
    errors = [abs(static_elasticity(_stiff_yoke(single, k)).midspan_mm_per_N - e0) / e0 for k in (1e7, 1e8)]
    assert errors[0] < 2e-4 and errors[1] < errors[0] / 3


def _stiff_yoke(single, k: float, spacing_m: float = 0.02):
    """``single`` as two half wires ``spacing_m`` apart on massless yokes of stiffness ``k`` that hang from
    the single wire's droppers (its stiffness, mass and clamps): mechanically ``single`` as k grows."""
    dr = single.catenary.droppers
    return yoked(halved_twin(single, spacing_m=spacing_m), catenary__twin_contact_wire__yoke_mass_kg=0.0,
                 catenary__twin_contact_wire__yoke_stiffness_N_per_m=k, catenary__droppers__EA_N=dr.EA_N,
                 catenary__droppers__mass_per_length_kg_per_m=dr.mass_per_length_kg_per_m,
                 catenary__droppers__clamp_mass_messenger_kg=dr.clamp_mass_messenger_kg,
                 catenary__droppers__clamp_mass_contact_kg=dr.clamp_mass_contact_kg)


def test_statics_command_lists_both_wires_of_a_yoke_line(capsys):
    argv = ["statics", "benchmark-55m-twin", "--spans", "3", "--set", "scenario.element_length_m=1.0",
            "--set", "catenary.twin_contact_wire.droppers=yoke"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "span 2 (middle, contact wire 0)" in out and "per contact wire and span" in out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit() and "ordinary" in line]
    assert sorted({int(r[0]) for r in rows}) == [0, 1]
    assert all(float(r[-1]) < 0.1 for r in rows)  # |z - design| max [mm] at each wire's clamps


# --------------------------------------------------------------------------------------------- dynamics


def _run(case, layout: str = "chain"):
    """``case`` simulated from statics form-found to 1e-10 m (so that form-finding's tolerance does not
    differ between the lines compared)."""
    from warpcat.engine.batch import Batch
    from warpcat.engine.layouts import make_stepper, run_to_end
    from warpcat.result import Result

    st = solve_statics(case, height_tol_m=1e-10, max_corrections=200)
    batch = Batch([build_system(case, statics=st)], "cpu")
    run_to_end(make_stepper(batch, layout))
    return Result.from_batch(batch, {})


@pytest.mark.slow
def test_a_stiff_yoke_gives_the_single_wire_contact_force():
    """Two half wires on stiff massless yokes hanging from the single wire's droppers are the single wire:
    the contact force converges to the single wire's at first order in the yoke's compliance, 1/k. The
    comparison is over the first 500 samples (0.25 s at 150 km/h): later the dropper slack events (a few
    dozen on this short line) amplify any difference, the same way whatever its size, as they do between
    two time steps of the single wire itself. All runs take the stiffest line's time step."""
    single = small_benchmark(**{"scenario.precision": "float64", "scenario.element_length_m": 1.0,
                                "scenario.speed_kmh": 150.0})
    cases = [single, _stiff_yoke(single, 1e6), _stiff_yoke(single, 1e7)]
    dt = min(build_system(c).dt_s for c in cases)
    runs = [_run(c.with_overrides({"scenario.time_step_s": dt})) for c in cases]
    ref = runs[0].contact_force_N[0, 0]
    scale = np.nanmax(np.abs(ref))
    errors = []
    for r in runs[1:]:
        f = r.contact_force_N[0, 0]
        errors.append(np.nanmax(np.abs(f[:500] - ref[:500])) / scale)
        # the two wires carry equal halves and add up to the total
        parts = r.contact_force_wire_N[0, 0]
        on = np.isfinite(f)
        assert np.abs(parts[0][on] - parts[1][on]).max() < 1e-8 * scale
        assert np.abs(parts.sum(axis=0)[on] - f[on]).max() <= 1e-12 * scale
    assert errors[1] < 5e-4  # 2.9e-4 measured
    assert 7 < errors[0] / errors[1] < 13  # first order in 1 / k


@pytest.mark.slow
def test_the_layouts_agree_on_a_yoke_line():
    """variant, chain and gather give the same contact force to the bit on the CPU on a line with yokes."""
    case = yoked(catenary__twin_contact_wire__spacing_m=0.1).with_overrides({"scenario.precision": "float64"})
    forces = {lay: _run(case, lay).contact_force_N for lay in ("variant", "chain", "gather")}
    assert np.array_equal(forces["variant"], forces["chain"], equal_nan=True)
    assert np.array_equal(forces["variant"], forces["gather"], equal_nan=True)


def test_a_yoke_line_as_built_has_one_length_error_per_yoke_dropper():
    irr = {"catenary__irregularity__seed": 5, "catenary__irregularity__dropper_length_std_m": 0.003,
           "catenary__irregularity__wear_fraction": 0.1}
    st = solve_statics(yoked(**irr))
    real = st.realisation
    assert real.dropper_dL0_m.shape == (27,) and np.all(real.dropper_dL0_m != 0)
    assert st.residual_N < 1e-3 and (st.dropper_forces_N > 0).all()
    for c in st.mesh.contact_chains:  # both wires worn, the yokes not
        assert (real.node_wear[c] == 0.1).all()
    assert (real.node_wear[st.mesh.node_kind == YOKE] == 0).all()


@pytest.mark.slow
def test_a_line_of_sections_with_yoked_twin_wires_hangs_at_its_design_heights():
    case = warpcat.load_case("benchmark-55m-sections").with_overrides(
        {"catenary.twin_contact_wire.spacing_m": 0.1, "catenary.twin_contact_wire.droppers": "yoke",
         "scenario.element_length_m": 1.0})
    st = warpcat.statics(case)
    design = st.design_height_at_droppers_m
    dropper, node = st.mesh.held_contact_nodes()
    assert st.mesh.n_contact_wires == 6 and len(node) == 2 * len(design)
    assert np.abs(st.X_m[node, 2] - design[dropper]).max() < 1e-4
