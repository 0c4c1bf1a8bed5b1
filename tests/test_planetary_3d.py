"""The 3-D lumped planetary stage (``planar = false``): out-of-plane coordinates [z, tilt_x,
tilt_y] per body (exudyn_bevel.multibody.planetary_out_of_plane).

Independent checks written here: the out-of-plane mass and stiffness matrices assembled in
numpy from the model's formulas (supports, pin axial displacement z_c + tilt_x_c y - tilt_y_c x,
bearing tilt, mesh tilting k b^2/12 about the in-plane axis perpendicular to Lin & Parker's
line of action psi_sn = psi_n - alpha, psi_rn = psi_n + alpha); the decoupling from the
planar model (Lin & Parker 1999, tests/test_planetary_modes.py); closed forms of the
decoupled frequencies; the mode classes predicted by the cyclic symmetry of equally spaced
planets; the generalised forces as minus the gradient of the potential written here (exact in
the carrier angle); a dynamic run against the planar one.
"""
from __future__ import annotations

import dataclasses
import math

import exudyn as exu
import numpy as np
import pytest
import scipy.linalg as sla

from exudyn_bevel.errors import ParameterError
from exudyn_bevel.multibody.planetary import PlanetaryStageParameters
from exudyn_bevel.multibody.planetary_out_of_plane import (mesh_tilt_force, pin_axial_force,
                                                           tilt_vectors)
from exudyn_bevel.multibody.expression_ops import FLOAT_OPS
from exudyn_bevel.studies.modes import (load_stages, planetary_system, run_modes,
                                        stage_modes)
from test_planetary_modes import clusters, consistent_stage, lin_parker, rigid_rotation
from planetary_helpers import central_gradient

#: out-of-plane data added to Lin & Parker's example (their Table 1 has none): supports and
#: planet bearings as stiff axially as radially (1e8 N/m), tilting 1e6 N m/rad, 20 mm face
OUT_OF_PLANE = dict(planar=False, face_width_mm=20.0,
                    sun_axial_stiffness_N_per_m=1e8, ring_axial_stiffness_N_per_m=1e8,
                    carrier_axial_stiffness_N_per_m=1e8, sun_tilt_stiffness_Nm_per_rad=1e6,
                    ring_tilt_stiffness_Nm_per_rad=1e6, carrier_tilt_stiffness_Nm_per_rad=1e6,
                    planet_axial_stiffness_N_per_m=1e8, planet_tilt_stiffness_Nm_per_rad=1e6)
BODIES = ("sun", "ring", "carrier")


def stage3d(planets: int = 3, **changes) -> PlanetaryStageParameters:
    return dataclasses.replace(lin_parker(planets), **{**OUT_OF_PLANE, **changes})


def linearised(p: PlanetaryStageParameters):
    """(M, K, in-plane indices, out-of-plane indices) of the assembled stage at rest."""
    sc, mbs, items = planetary_system(p)
    m, k = (np.asarray(a, dtype=float) for a in mbs.ComputeLinearizedSystem()[:2])
    idx = items.ode2_indices(mbs)
    n_ip = 3 * (3 + p.planets)
    return m, k, idx[:n_ip], idx[n_ip:]


def frequencies(m, k) -> np.ndarray:
    w2 = sla.eigh(0.5 * (k + k.T), m, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * math.pi)


# ---- independent numpy assembly ------------------------------------------------------------
def out_of_plane_matrices(p: PlanetaryStageParameters):
    """M, K over [sun, ring, carrier, planet1..N] x (z, tilt_x, tilt_y) at carrier angle 0."""
    n = 3 * (3 + p.planets)
    k = np.zeros((n, n))
    diag = []
    for b in BODIES + ("planet",) * p.planets:
        j = getattr(p, f"{b}_inertia_kgm2")
        jd = getattr(p, f"{b}_diametral_inertia_kgm2")
        jd = j / 2 if jd is None else jd           # a lamina: J_d = J / 2
        diag += [getattr(p, f"{b}_mass_kg"), jd, jd]

    def spring(stiffness, entries):
        g = np.zeros(n)
        for i, v in entries:
            g[i] += v
        k[:, :] += stiffness * np.outer(g, g)

    for j, b in enumerate(BODIES):
        spring(getattr(p, f"{b}_axial_stiffness_N_per_m"), [(3 * j, 1.0)])
        for c in (1, 2):
            spring(getattr(p, f"{b}_tilt_stiffness_Nm_per_rad"), [(3 * j + c, 1.0)])
    a = p.pressure_angle_rad
    b_face = p.face_width_mm * 1e-3
    rc = p.radius_m("carrier")
    for i, psi in enumerate(p.planet_angles_rad):
        q = 9 + 3 * i
        x, y = rc * math.cos(psi), rc * math.sin(psi)
        # pin: z_c + tilt_x_c y - tilt_y_c x (the z of theta_c x r_pin)
        spring(p.planet_axial_stiffness_N_per_m, [(q, 1.0), (6, -1.0), (7, -y), (8, x)])
        for c in (1, 2):
            spring(p.planet_tilt_stiffness_Nm_per_rad, [(q + c, 1.0), (6 + c, -1.0)])
        for centre, k_mesh, angle in ((0, p.sun_planet_stiffness_N_per_m, psi - a),
                                      (3, p.ring_planet_stiffness_N_per_m, psi + a)):
            # line of action (-sin, cos)(angle): tilt axis perpendicular to it in the plane
            tx, ty = math.cos(angle), math.sin(angle)
            spring(k_mesh * b_face ** 2 / 12.0,
                   [(centre + 1, tx), (centre + 2, ty), (q + 1, -tx), (q + 2, -ty)])
    return np.diag(diag), k


def planet_tilt_closed_form(p: PlanetaryStageParameters) -> np.ndarray:
    """Frequencies (Hz) of a planet's own tilts with every central member still: in the
    planet's frame the mesh tilt axes sit at -alpha (sun) and +alpha (ring) from radial."""
    a = p.pressure_angle_rad
    k = p.planet_tilt_stiffness_Nm_per_rad * np.eye(2)
    for k_mesh, angle in ((p.sun_planet_stiffness_N_per_m, -a),
                          (p.ring_planet_stiffness_N_per_m, a)):
        t = np.array([math.cos(angle), math.sin(angle)])
        k += k_mesh * (p.face_width_mm * 1e-3) ** 2 / 12.0 * np.outer(t, t)
    jd = p.planet_inertia_kgm2 / 2
    return np.sqrt(np.linalg.eigvalsh(k) / jd) / (2 * math.pi)


# ---- decoupling and the independent assembly ----------------------------------------------
@pytest.mark.parametrize("planets", [3, 4])
def test_in_plane_part_is_the_planar_stage_and_decoupled(planets):
    p3 = stage3d(planets)
    m, k, ip, oop = linearised(p3)
    m2, k2, ip2, _ = linearised(lin_parker(planets))
    scale = float(np.abs(k).max())
    # the coupling blocks: only the tilt objects' force on the carrier angle, quadratic in the
    # out-of-plane coordinates, seen by the numerical Jacobian's step (~1e-14 measured)
    assert np.abs(k[np.ix_(ip, oop)]).max() <= 1e-12 * scale
    assert np.abs(k[np.ix_(oop, ip)]).max() <= 1e-12 * scale
    assert np.abs(m[np.ix_(ip, oop)]).max() == 0.0
    f_planar = frequencies(m2[np.ix_(ip2, ip2)], k2[np.ix_(ip2, ip2)])
    f_ip = frequencies(m[np.ix_(ip, ip)], k[np.ix_(ip, ip)])
    # same objects, same Jacobian: equal up to the eigensolver's rounding
    np.testing.assert_allclose(f_ip[1:], f_planar[1:], rtol=1e-9)
    # the whole system's spectrum is the union of the two blocks'
    f_all = frequencies(m, k)
    f_oop = frequencies(m[np.ix_(oop, oop)], k[np.ix_(oop, oop)])
    union = np.sort(np.concatenate([f_planar, f_oop]))
    np.testing.assert_allclose(f_all[1:], union[1:], rtol=1e-9)


@pytest.mark.parametrize("planets, changes", [
    (3, {}), (4, {}), (5, {}),
    (4, {"planet_angles_deg": (0.0, 80.0, 185.0, 260.0), "ring_diametral_inertia_kgm2": 0.04}),
    (3, {"sun_axial_stiffness_N_per_m": 0.0, "carrier_tilt_stiffness_Nm_per_rad": 0.0,
         "planet_tilt_stiffness_Nm_per_rad": 0.0}),
])
def test_out_of_plane_block_equals_independent_assembly(planets, changes):
    p = stage3d(planets, **changes)
    m, k, _, oop = linearised(p)
    m_ref, k_ref = out_of_plane_matrices(p)
    # the builder orders its out-of-plane coordinates as the numpy model does
    np.testing.assert_allclose(m[np.ix_(oop, oop)], m_ref, rtol=0, atol=1e-15)
    # forces linear in these coordinates at a fixed carrier angle: the numerical Jacobian is
    # exact to rounding (1e-16 of the largest entry measured); 1e-10 of it bounds that
    np.testing.assert_allclose(k[np.ix_(oop, oop)], k_ref, rtol=0,
                               atol=1e-10 * np.abs(k_ref).max())
    f = frequencies(m[np.ix_(oop, oop)], k[np.ix_(oop, oop)])
    f_ref = frequencies(m_ref, k_ref)
    big = f_ref > 1.0                    # free members (0 Hz): compared absolutely below
    np.testing.assert_allclose(f[big], f_ref[big], rtol=1e-8)
    assert np.all(f[~big] < 1e-3)
    # free: the sun axially; with neither carrier nor planet tilting stiffness, the carrier
    # tilting with the planets following it axially (two directions)
    assert int(np.sum(~big)) == (3 if changes.get("sun_axial_stiffness_N_per_m") == 0.0
                                 else 0)


def test_mesh_tilting_stiffness_is_k_b2_over_12():
    """Doubling the face width quadruples the mesh tilting stiffness the builder reports."""
    sc, mbs, items = planetary_system(stage3d(3))
    sc2, mbs2, items2 = planetary_system(stage3d(3, face_width_mm=40.0))
    got = items.out_of_plane.mesh_tilt_stiffness_Nm_per_rad
    assert got["sun"] == pytest.approx((5e8 * 0.02 ** 2 / 12,) * 3, rel=1e-12)
    assert items2.out_of_plane.mesh_tilt_stiffness_Nm_per_rad["ring"] == pytest.approx(
        tuple(4 * v for v in got["ring"]), rel=1e-12)


# ---- mode classes and closed forms --------------------------------------------------------
@pytest.mark.parametrize("planets", [3, 4, 5])
def test_out_of_plane_mode_classes_and_closed_forms(planets):
    """Cyclic symmetry of N equally spaced planets: the out-of-plane coordinates split into
    the symmetric family (central z, planets alike: 4 axial modes plus 2 planet-tilt modes
    with the central members still), the pairs (central tilts: 6 tilt pairs) and the planet
    modes. A spur planet's tilts reach no central axial motion, so its two tilt frequencies
    repeat in the symmetric family: multiplicity N - 2; its axial one N - 3."""
    p = stage3d(planets)
    modes = stage_modes(p)
    got = [(f, kind, mult) for f, kind, mult, _ in clusters(modes)]
    oop = [c for c in got if _is_out_of_plane(modes, c[0])]
    assert "mixed" not in modes.kinds
    assert {c[1] for c in oop} == {"axial", "tilt", "planet"}
    axial = [c for c in oop if c[1] == "axial"]
    tilt = [c for c in oop if c[1] == "tilt"]
    planet = [c for c in oop if c[1] == "planet"]
    assert len(axial) == 4 and all(c[2] == 1 for c in axial)
    assert len(tilt) == 6 and all(c[2] == 2 for c in tilt)
    expected_planet = sorted([(planets - 2, f) for f in planet_tilt_closed_form(p)]
                             + ([(planets - 3, math.sqrt(1e8 / 0.66) / (2 * math.pi))]
                                if planets > 3 else []), key=lambda x: x[1])
    assert [c[2] for c in planet] == [m for m, _ in expected_planet]
    # rounding of the eigensolver only (the block is exact): 1e-9
    for (f, _, _), (_, f_ref) in zip(planet, expected_planet):
        assert f == pytest.approx(f_ref, rel=1e-9)
    # spur meshes carry no axial force: sun and ring translate axially on their supports
    for body in ("sun", "ring"):
        f_ref = math.sqrt(1e8 / getattr(p, f"{body}_mass_kg")) / (2 * math.pi)
        assert any(abs(f - f_ref) <= 1e-9 * f_ref for f, _, _ in axial), body
    assert sum(m for _, _, m in oop) == 3 * (planets + 3)


def _is_out_of_plane(modes, f) -> bool:
    i = int(np.argmin(np.abs(modes.frequencies_hz - f)))
    names = np.array(modes.coordinate_names)
    oop = np.array([n.endswith(("_z", "_tilt_x", "_tilt_y")) for n in names])
    shape = modes.shapes[:, i]
    return float(np.sum(shape[oop] ** 2)) > 0.5 * float(np.sum(shape ** 2))


@pytest.mark.parametrize("planets", [3, 4])
def test_vanishing_face_width_decouples_the_planet_tilts(planets):
    """b -> 0: no mesh tilting stiffness; planet tilts with zero net moment on the carrier
    (sum of the tilt vectors 0: 2 N - 2 of them) at sqrt(k_pt / J_d); sun and ring tilt on
    their supports alone (pairs at sqrt(k_t / J_d))."""
    p = stage3d(planets, face_width_mm=1e-6)
    modes = stage_modes(p)
    got = clusters(modes)
    f_pt = math.sqrt(1e6 / (p.planet_inertia_kgm2 / 2)) / (2 * math.pi)
    (hit,) = [c for c in got if abs(c[0] - f_pt) <= 1e-9 * f_pt]
    assert hit[1] == "planet" and hit[2] == 2 * planets - 2
    for body in ("sun", "ring"):
        f_ref = math.sqrt(1e6 / (getattr(p, f"{body}_inertia_kgm2") / 2)) / (2 * math.pi)
        (c,) = [c for c in got if abs(c[0] - f_ref) <= 1e-9 * f_ref]
        assert c[1] == "tilt" and c[2] == 2


def test_unequal_spacing_breaks_the_tilt_pairs():
    modes = stage_modes(stage3d(4, planet_angles_deg=(0.0, 80.0, 185.0, 260.0)))
    assert "tilt" not in modes.kinds and "axial" in modes.kinds


def test_planar_classification_is_unchanged_by_the_3d_block():
    """The in-plane modes of the 3-D stage are the planar stage's, kind and multiplicity
    included, mode for mode."""
    for planets in (3, 4):
        modes = stage_modes(stage3d(planets))
        in_plane = [c for c in clusters(modes) if not _is_out_of_plane(modes, c[0])]
        planar = clusters(stage_modes(lin_parker(planets)))
        assert [(k, m) for _, k, m, _ in in_plane] == [(k, m) for _, k, m, _ in planar]
        np.testing.assert_allclose([c[0] for c in in_plane[1:]], [c[0] for c in planar[1:]],
                                   rtol=1e-9)


# ---- forces exact in the carrier angle ----------------------------------------------------
def test_out_of_plane_forces_are_minus_the_potential_gradient_and_compile(implementation):
    """Pin axial spring and mesh tilting spring: Q = -dV/dq with V written here (p = R(phi)
    p0, t = R(phi) t0) by central differences, at random states with large carrier angles;
    the compiled functions equal the Python ones (native: to the bit, the float operations
    replayed; symbolic: 1e-12, another evaluation order)."""
    from exudyn_bevel.multibody.compiled import compiled_generic_force
    k, pin0, kappa, t0 = 1e8, (0.07, -0.04), 3e4, (0.6, 0.8)
    a_vec, b_vec = tilt_vectors(t0, (1, 2), (4, 5), 7)

    def v_pin(q):
        c, s = math.cos(q[6]), math.sin(q[6])
        x, y = c * pin0[0] - s * pin0[1], s * pin0[0] + c * pin0[1]
        return 0.5 * k * (q[0] - q[3] - q[4] * y + q[5] * x) ** 2

    def v_tilt(q):
        c, s = math.cos(q[6]), math.sin(q[6])
        t = (c * t0[0] - s * t0[1], s * t0[0] + c * t0[1])
        return 0.5 * kappa * (t[0] * (q[1] - q[4]) + t[1] * (q[2] - q[5])) ** 2

    cases = [(lambda ops, q: pin_axial_force(ops, q, k, pin0), v_pin),
             (lambda ops, q: mesh_tilt_force(ops, q, kappa, a_vec, b_vec, 6, 7), v_tilt)]
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    rng = np.random.default_rng(5)
    for build, energy in cases:
        sym = compiled_generic_force(mbs, 7, lambda ops, t, q, q_t: build(ops, q))
        assert sym.implementation == implementation
        for _ in range(30):
            q = rng.normal(0.0, 1e-4, 7)
            q[6] = rng.uniform(-20.0, 20.0)
            force = np.array(build(FLOAT_OPS, list(q)))
            grad = central_gradient(energy, q, [1e-9] * 6 + [1e-6])
            # central differences of a quadratic (exact but for rounding ~eps V / h) and of
            # sin/cos in phi (h^2): 1e-6 of the largest force bounds both
            scale = float(np.abs(force).max())
            np.testing.assert_allclose(force, -grad, rtol=0, atol=1e-6 * scale)
            got = np.array(sym.evaluate(mbs, 0.0, list(q), [0.0] * 7))
            if implementation == "native":
                assert np.array_equal(got, force)
            else:
                np.testing.assert_allclose(got, force, rtol=0, atol=1e-12 * scale)


# ---- a dynamic run ----------------------------------------------------------------------
def _run(p: PlanetaryStageParameters, backend: str, oop_velocity: float = 0.0,
         duration: float = 0.01):
    from exudyn_bevel.multibody.planetary import add_planetary_stage
    from exudyn.itemInterface import LoadCoordinate, MarkerNodeCoordinate
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    items = add_planetary_stage(mbs, p, backend=backend)
    m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=items.nodes["sun"], coordinate=2))
    mbs.AddLoad(LoadCoordinate(markerNumber=m, load=20.0))       # N m: the carrier turns
    mbs.Assemble()
    if oop_velocity:
        v = np.zeros(mbs.systemData.ODE2Size())
        v[mbs.GetNodeODE2Index(items.out_of_plane.nodes["planet1"])] = oop_velocity
        mbs.systemData.SetODE2Coordinates_t(list(v), exu.ConfigurationType.Initial)
    q, v = _rk44(mbs, int(round(duration / 1e-5)), duration)
    return mbs, items, q, v


def _rk44(mbs, steps: int, end_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Final coordinates and rates of a quiet fixed-step RK44 run of the assembled mbs."""
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = steps
    ss.timeIntegration.endTime = end_s
    ss.timeIntegration.verboseMode = 0
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.RK44)
    return (np.array(mbs.systemData.GetODE2Coordinates()),
            np.array(mbs.systemData.GetODE2Coordinates_t()))


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_dynamic_run_stays_at_rest_out_of_plane_and_matches_the_planar_run(backend):
    planar = consistent_stage()
    mbs, items, q, v = _run(dataclasses.replace(planar, **OUT_OF_PLANE), backend)
    mbs2, items2, q2, v2 = _run(planar, backend)
    ip = items.ode2_indices(mbs)[:18]
    oop = items.ode2_indices(mbs)[18:]
    ip2 = items2.ode2_indices(mbs2)
    phi = q[mbs.GetNodeODE2Index(items.carrier_spin_node)]
    assert abs(phi) > 1e-3                      # the carrier did turn (rad)
    # nothing excites the out-of-plane coordinates: they stay exactly at rest
    assert np.abs(q[oop]).max() == 0.0 and np.abs(v[oop]).max() == 0.0
    # the same in-plane equations (a block-diagonal mass matrix solved as a whole): equal to
    # rounding (bitwise equal measured, both backends)
    for a, b in ((q[ip], q2[ip2]), (v[ip], v2[ip2])):
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()


def test_out_of_plane_free_vibration_with_a_turning_carrier_keeps_its_energy():
    """Axial and tilt kicks on two planets while the whole stage turns rigidly (radii closing,
    no torsional supports, no load): the out-of-plane springs read the carrier angle and their
    force on it is -dV/dphi, so the total energy stays constant to the RK4 error."""
    from exudyn_bevel.multibody.planetary import add_planetary_stage
    p = dataclasses.replace(consistent_stage(ring_torsional_stiffness_Nm_per_rad=0.0),
                            **OUT_OF_PLANE)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    items = add_planetary_stage(mbs, p)
    mbs.Assemble()
    v0 = np.zeros(mbs.systemData.ODE2Size())
    w = 100.0                                 # rad/s of every body about the stage axis
    for name, node in items.nodes.items():
        i = mbs.GetNodeODE2Index(node)
        if name.startswith("planet"):
            psi = p.planet_angles_rad[int(name[6:]) - 1]
            rc = p.radius_m("carrier")
            v0[i:i + 3] = [-w * rc * math.sin(psi), w * rc * math.cos(psi), -w]
        elif name != "carrier":
            v0[i + 2] = w
    v0[mbs.GetNodeODE2Index(items.carrier_spin_node)] = w
    v0[mbs.GetNodeODE2Index(items.out_of_plane.nodes["planet1"])] = 0.05           # m/s
    v0[mbs.GetNodeODE2Index(items.out_of_plane.nodes["planet2"]) + 1] = 5.0        # rad/s
    v0[mbs.GetNodeODE2Index(items.out_of_plane.nodes["carrier"]) + 2] = 2.0        # rad/s
    mbs.systemData.SetODE2Coordinates_t(list(v0), exu.ConfigurationType.Initial)
    m_full = np.asarray(mbs.ComputeLinearizedSystem()[0])
    q, v = _rk44(mbs, 4000, 0.01)                    # h = 2.5 us: the 9 kHz tilt modes
    assert abs(q[mbs.GetNodeODE2Index(items.carrier_spin_node)]) > 0.9     # rad turned
    oop = items.ode2_indices(mbs)[18:]
    e_oop0 = 0.5 * v0[oop] @ m_full[np.ix_(oop, oop)] @ v0[oop]
    e0 = 0.5 * v0 @ m_full @ v0
    phi = q[mbs.GetNodeODE2Index(items.carrier_spin_node)]
    e1 = 0.5 * v @ m_full @ v + _potential(mbs, q, rigid_rotation(mbs, items, phi))
    # RK4's error: 8.6e-6 of the out-of-plane energy measured (30x less at h / 2); with the
    # force on phi left out of both spring kinds: 8.4e-5 (dV/dphi oscillates with the fast
    # out-of-plane modes and mostly averages out; test_out_of_plane_forces_... checks it
    # pointwise). 3e-5 lies between
    assert abs(e1 - e0) <= 3e-5 * e_oop0, (e0, e1, e_oop0)


def _potential(mbs, q, q_ref) -> float:
    """Potential energy at q relative to q_ref (a state without deflection): the path
    integral of the generalised forces along the straight line (midpoint rule; conservative
    forces, so any path gives the same V)."""
    from exudyn_bevel.multibody import model as mdl
    total, steps = 0.0, 200
    zero = np.zeros_like(q)
    dq = q - q_ref
    for i in range(steps):
        _, r = mdl.ode2_mass_and_residual(mbs, q_ref + (i + 0.5) / steps * dq, zero, 0.0)
        total -= float(np.asarray(r) @ dq) / steps
    return total


# ---- input ------------------------------------------------------------------------------
@pytest.mark.parametrize("changes, words", [
    ({"sun_axial_stiffness_N_per_m": -1.0}, ["sun_axial_stiffness_N_per_m = -1.0", "[0, inf]"]),
    ({"ring_tilt_stiffness_Nm_per_rad": -5.0}, ["ring_tilt_stiffness_Nm_per_rad = -5.0"]),
    ({"planet_axial_stiffness_N_per_m": 0.0}, ["planet_axial_stiffness_N_per_m = 0.0",
                                               "(0, inf]"]),
    ({"planet_tilt_stiffness_Nm_per_rad": float("nan")}, ["planet_tilt_stiffness_Nm_per_rad"]),
    ({"carrier_diametral_inertia_kgm2": 0.0}, ["carrier_diametral_inertia_kgm2 = 0.0"]),
    ({"carrier_axial_stiffness_N_per_m": None}, ["planar = false needs",
                                                 "carrier_axial_stiffness_N_per_m"]),
    ({"face_width_mm": None}, ["face_width_mm", "k b^2 / 12"]),
    ({"planar": "no"}, ["planar = 'no'"]),
])
def test_bad_3d_input_names_the_key(changes, words):
    with pytest.raises(ParameterError) as exc:
        stage3d(3, **changes)
    for w in words:
        assert w in str(exc.value)


def test_out_of_plane_keys_are_refused_for_a_planar_stage():
    with pytest.raises(ParameterError, match="planet_tilt_stiffness_Nm_per_rad = 1.0.*planar = "
                                             "false only"):
        dataclasses.replace(lin_parker(3), planet_tilt_stiffness_Nm_per_rad=1.0)


def test_modes_command_on_the_3d_example(tmp_path):
    """``modes --config`` of examples/lin_parker_1999_3d.toml (L&P's stage, planar = false,
    the out-of-plane data of OUT_OF_PLANE): the kinds in modes.csv, the frequencies of the
    stage built from the parameters here."""
    import csv
    from test_planetary_modes import EXAMPLE
    example = EXAMPLE.with_name("lin_parker_1999_3d.toml")
    (stage,) = load_stages(example)
    assert stage == dataclasses.replace(stage3d(3), name="lin_parker_1999_3d")
    run_modes(example, tmp_path / "out")
    with open(tmp_path / "out" / "modes.csv") as fh:
        rows = list(csv.DictReader(fh))
    kinds = [r["kind"] for r in rows]
    assert len(rows) == 2 * 3 * (3 + 3)
    assert kinds.count("axial") == 4 and kinds.count("tilt") == 12
    ref = stage_modes(stage3d(3))
    np.testing.assert_allclose([float(r["frequency_hz"]) for r in rows], ref.frequencies_hz,
                               rtol=1e-12)


def test_drivetrain_with_a_3d_stage_runs_like_the_planar_one():
    """add_drivetrain takes a planar = false stage: from its loaded static state the run's
    mesh forces equal the planar chain's (each from its own Newton static state, to 1e-9 of
    the largest force: 2e-10 measured; 1e-8 bounds it) and the out-of-plane coordinates stay
    at rest; its modes add the out-of-plane ones and keep the in-plane frequencies."""
    import copy
    from test_drivetrain import chain
    from exudyn_bevel.multibody.drivetrain import DrivetrainDescription
    from exudyn_bevel.multibody.parameters import SolverSettings
    from exudyn_bevel.studies.drivetrain import drivetrain_modes, run_drivetrain
    planar = chain()
    data = copy.deepcopy(planar)
    data["stage"][2].update(OUT_OF_PLANE)
    d2, d3 = (DrivetrainDescription.from_mapping(x) for x in (planar, data))
    solver = SolverSettings(duration_s=0.004, step_s=1e-5, sample_rate_hz=5000.0)
    r2 = run_drivetrain(d2, solver, backend="python")
    r3 = run_drivetrain(d3, solver, backend="python")
    for name, f in r2.mesh_force_N.items():
        assert np.max(np.abs(r3.mesh_force_N[name] - f)) <= 1e-8 * np.max(np.abs(f)), name
    st = r3.items.stages["planet"]
    oop = [r3.mbs.GetNodeODE2Index(nd) + c for nd in st.out_of_plane.nodes.values()
           for c in range(3)]
    # the static Newton step (lstsq over all coordinates) leaves rounding there: 2e-26 m
    # (rad) measured; a real out-of-plane response would be ~1e-6
    assert np.abs(r3.q[:, oop]).max() <= 1e-18
    m2, m3 = drivetrain_modes(d2), drivetrain_modes(d3)
    # 3 (3 + 3) out-of-plane coordinates, the fixed ring's 3 held
    assert m3.frequencies_hz.size == m2.frequencies_hz.size + 15
    assert {"axial", "tilt"} <= set(m3.kinds)
    for f in m2.frequencies_hz[1:]:
        # two Newton static states (1e-9) linearised numerically: 2e-8 measured
        assert np.min(np.abs(m3.frequencies_hz - f)) <= 1e-7 * f


@pytest.mark.parametrize("ring_fixed", [True, False])
def test_compiled_out_of_plane_run_equals_the_python_one(ring_fixed):
    """Out-of-plane kicks with the carrier turning under a sun torque, 2 ms: the compiled
    objects (7 coordinates; a fixed ring's mesh tilting object 4) follow the Python ones.
    Same formulas in another evaluation order: rounding only (3e-12 of the largest measured,
    the fixed ring's merged compiled meshes; 1e-9 bounds it)."""
    p = stage3d(3, ring_fixed=ring_fixed)
    runs = [_run(p, b, oop_velocity=0.05, duration=0.002) for b in ("python", "compiled")]
    (mbs, items, q, v), (_, _, qc, vc) = runs
    if ring_fixed:
        # the held ring is no coordinate of its mesh tilting objects (Exudyn's explicit
        # solvers move locked coordinates inside a step: tests/test_compiled_mesh.py)
        for i, o in enumerate(items.out_of_plane.mesh_tilts["ring"]):
            assert [int(n) for n in mbs.GetObject(o)["nodeNumbers"]] == [
                items.out_of_plane.nodes[f"planet{i + 1}"], items.carrier_spin_node]
    assert items.coordinate("planet2", "tilt_y") == (items.out_of_plane.nodes["planet2"], 2)
    oop = items.ode2_indices(mbs)[18:]
    assert np.abs(q[oop]).max() > 1e-7                       # it moved out of plane
    for a, b in ((qc, q), (vc, v)):
        for idx in (oop, items.ode2_indices(mbs)[:18]):
            assert np.abs(a[idx] - b[idx]).max() <= 1e-9 * np.abs(b[idx]).max()


def test_frequencies_scale_with_sqrt_of_every_stiffness():
    """``scaled(s)`` multiplies the out-of-plane stiffnesses too (mesh tilting through k)."""
    p = stage3d(4)
    base = stage_modes(p).frequencies_hz
    scaled = stage_modes(p.scaled(2.5)).frequencies_hz
    np.testing.assert_allclose(scaled[1:], math.sqrt(2.5) * base[1:], rtol=1e-6)


def test_pem_stage_tilting_uses_the_mean_table_stiffness():
    """A stage sized by module_mm with PEM meshes (tests/test_planetary_faults.py): the mesh
    tilting stiffness is b^2/12 times the table's mean over a revolution (the builder
    integrates the pairs' piecewise-linear stiffness exactly), here the plain average of
    k_m(theta) at 100 k midpoints (jumps at the pair handovers: 6e-6 apart measured, the same
    at 400 k; 1e-4 bounds it)."""
    from test_planetary_faults import stage_table
    from exudyn_bevel.studies.modes import stages_from_mapping
    table = stage_table(**{k: v for k, v in OUT_OF_PLANE.items() if k != "face_width_mm"})
    (p,) = stages_from_mapping({"stage": [table]})
    sc, mbs, items = planetary_system(p)
    pem = p.pem_tables()
    b = p.face_width_mm * 1e-3
    for mesh, tables in (("sun", pem.sun), ("ring", pem.ring)):
        theta = (np.arange(100_000) + 0.5) * (2 * math.pi / 100_000)
        mean = float(np.mean(tables[0].mesh_stiffness(theta)))
        got = items.out_of_plane.mesh_tilt_stiffness_Nm_per_rad[mesh]
        assert got[0] == pytest.approx(mean * b * b / 12, rel=1e-4), mesh
        assert mean > 1e8                           # a real PEM stiffness (N/m)
