"""The `modes` stage on small cases: files, and the physics of a one-rod skeleton."""

import copy
import json
import math
import tomllib

import h5py
import numpy as np
import pytest

from fsi.case import load_case, parse_case
from fsi.errors import UserError
from fsi.pipeline import run_pipeline
from casedata import CASES, MINIMAL_CASE

D, L, E, G, RHO = 1e-3, 0.15, 1.5e11, 5e9, 1600.0


def _spar_case(**structure):
    data = copy.deepcopy(MINIMAL_CASE)
    data["wing"]["semi_span"] = L
    data["structure"] = {
        "model": "beam",
        "skin_areal_density": 0.0,
        "modes": 6,
        "rods": [
            {"name": "spar", "points": [[0.0, 0.0, 0.0], [0.0, L, 0.0]], "elements": 20,
             "section": {"shape": "circular", "diameter": D}, "material": {"E": E, "G": G, "density": RHO}}
        ],
    }
    data["structure"].update(structure)
    return parse_case(data)


def test_modes_stage_of_a_single_spar(tmp_path):
    """One clamped carbon spar, no skin: the first (double) frequency is the Euler-Bernoulli cantilever's,
    1.8751^2 sqrt(EI / (rho A L^4)) / (2 pi) (Blevins table 8-1), within 0.5 % (L/D = 150); the stage warns that
    E/(2G) - 1 is not a Poisson's ratio; the files of the stage exist and hold what they say."""
    outcomes = run_pipeline(_spar_case(), tmp_path, stages=["modes"], quiet=True)
    summary = {o.name: o.result.summary for o in outcomes}["modes"]
    f = np.array(summary["frequencies_hz"])
    assert np.all(np.diff(f) >= 0) and f.size == 6
    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64
    f1 = 1.8751**2 * math.sqrt(E * I / (RHO * A * L**4)) / (2 * math.pi)
    assert f[0] == pytest.approx(f1, rel=5e-3) and f[1] == pytest.approx(f1, rel=5e-3)
    assert summary["mass"] == pytest.approx(RHO * A * L, rel=1e-12)
    assert summary["dof"] == 6 * 20
    assert any("Poisson" in w for w in summary.get("warnings", []))
    # Spinning at the RMS flapping rate W (30 deg, 10 Hz) about the hinge axis x: the Southwell
    # relation f^2 = f0^2 + K (W / 2 pi)^2 with K = 1.193 for the bending along the axis (x;
    # centrifugal stiffening only) and 1.193 - 1 = 0.193 in the plane of rotation (z; the
    # softening -m W^2 takes 1), first mode of a uniform cantilever (Wright et al., J. Sound
    # Vib. 85, 1982: 3.5160 -> 3.6817 at unit nondimensional speed; Bramwell, Helicopter
    # Dynamics, sec. 7.2). Measured 1.1936 and 0.1937 at 20 elements; 0.005 allows for them.
    spin2 = (summary["flapping_rms_rate"] / (2 * math.pi)) ** 2
    southwell = np.sort((np.asarray(summary["frequencies_flapping_hz"][:2]) ** 2 - f[0] ** 2) / spin2)
    assert southwell == pytest.approx([0.193, 1.193], abs=5e-3)
    folder = tmp_path / "minimal" / "modes"
    with h5py.File(folder / "modes.h5") as h5:
        shapes = h5["shapes"][...]
        assert shapes.shape == (6, 21, 6)
        assert np.allclose(h5["frequencies_hz"][...], f)
        assert np.abs(shapes[:, 0, :]).max() == 0.0  # the clamped root node
    for name in ("modes.png", "vtk/mode_1.vtu", "vtk/modes.pvd", "summary.json"):
        assert (folder / name).is_file()


def test_skeleton_not_reaching_the_root_is_a_user_error(tmp_path):
    case = _spar_case(rods=[{"name": "floating", "points": [[0.0, 0.02, 0.0], [0.0, L, 0.0]], "elements": 4,
                             "section": {"shape": "circular", "diameter": D},
                             "material": {"E": E, "G": G, "density": RHO, "poisson": 0.3}}])
    with pytest.raises(UserError, match="root"):
        run_pipeline(case, tmp_path, stages=["modes"], quiet=True)


def test_bundled_flexible_wing_case_is_a_beam_case():
    """cases/flexible-wing-modes.toml validates and asks for the beam model; its rod values are physical."""
    case = load_case(CASES / "flexible-wing-modes.toml")
    assert case.structure.model == "beam" and len(case.structure.rods) >= 3
    for rod in case.structure.rods:
        assert 100e9 <= rod.material.E <= 200e9 and rod.material.poisson is not None
        assert 0.5e-3 <= rod.section.diameter <= 2e-3
    assert 0.02 <= case.structure.skin_areal_density <= 0.05


def test_tip_mass_lowers_the_frequency_as_the_frequency_equation_says(tmp_path):
    """A lumped mass M_t at the tip of the spar: first frequency from the clamped-free frequency equation
    with a tip mass, 1 + cos(l) cosh(l) + l (M_t / m) (cos(l) sinh(l) - sin(l) cosh(l)) = 0,
    omega = l^2 sqrt(EI / (rho A L^4)) (Blevins, Formulas for Natural Frequency and Mode Shape, beam with a tip mass,
    rotary inertia of the mass neglected), within 0.1 % (measured 1.9e-4 on 20 elements, a review). The geometry
    stage's wing_mass counts the tip masses (it left them out before)."""
    from scipy.optimize import brentq

    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64
    m_rod = RHO * A * L
    tip = 0.5 * m_rod
    case = _spar_case(lumped_masses=[{"mass": tip, "position": [0.0, L, 0.0]}])
    outcomes = run_pipeline(case, tmp_path, stages=["modes"], quiet=True)
    summary = outcomes[-1].result.summary
    geometry = {o.name: o.result.summary for o in outcomes}["geometry"]
    assert summary["mass"] == pytest.approx(m_rod + tip, rel=1e-12)
    assert geometry["wing_mass"] == pytest.approx(2.0 * (m_rod + tip), rel=1e-12)
    r = tip / m_rod
    lam = brentq(lambda l: 1 + math.cos(l) * math.cosh(l) + l * r * (math.cos(l) * math.sinh(l) - math.sin(l) * math.cosh(l)), 0.5, 1.875)
    f1 = lam**2 * math.sqrt(E * I / (RHO * A * L**4)) / (2 * math.pi)
    assert summary["frequencies_hz"][0] == pytest.approx(f1, rel=1e-3)


def test_a_lumped_mass_off_the_rods_keeps_its_position():
    """[structure] lumped_masses sit where the case puts them, on a rigid mount from the nearest node
    (fsi.builders.build_beam_model, structure.model.attached_masses): a mass 3 cm behind the spar's tip gives the
    model that mass with its first moment m r and second moment m r r^T at the tip node, so the wing's centre of
    mass and inertia are the case's (on the node alone its torsional inertia m r^2 would be lost)."""
    from fsi.builders import build_beam_model, case_skeleton, wing_lattice

    mass, position = 2e-3, np.array([-0.03, L, 0.0])
    case = _spar_case(lumped_masses=[{"mass": mass, "position": position.tolist()}])
    model = build_beam_model(case, case_skeleton(case, wing_lattice(case)))
    tip = int(np.argmin(np.linalg.norm(model.nodes - position, axis=1)))
    r = position - model.nodes[tip]
    assert np.linalg.norm(r) == pytest.approx(0.03, rel=1e-12)
    assert model.node_mass[tip] == pytest.approx(mass, rel=1e-14)
    np.testing.assert_allclose(model.node_first_moment[tip], mass * r, rtol=1e-14)
    np.testing.assert_allclose(model.node_second_moment[tip], mass * np.outer(r, r), rtol=1e-14)
    others = np.arange(model.n_nodes) != tip
    assert not model.node_first_moment[others].any() and not model.node_mass[others].any()


def test_the_summary_gives_the_rayleigh_damping_ratio_of_every_mode(tmp_path):
    """[structure] damping 0.02: the ratio is 0.02 at damping_modes (default the first two) and zeta_i = a / (2 w_i) +
    b w_i / 2 at the others (Clough & Penzien). The spar's first two are its (equal) flapwise and chordwise bending,
    so its second bending pair (6.27 w_1, Blevins) is damped 3.2 times as much: the stage warns, naming the mode
    damped most and damping_modes = [1, 3] (a user's trial found 16 times the ratio at the eighth mode without a
    word); with them the ratio is 0.02 at the second bending and below it in between. The coupled runs take the
    same coefficients (fsi.fsi_runs.rayleigh_of)."""
    from fsi.builders import build_beam_model, case_skeleton, wing_lattice
    from fsi.fsi_runs import rayleigh_of

    for pair in ([1, 2], [1, 3]):
        case = _spar_case(damping=0.02, damping_modes=pair)
        outcomes = run_pipeline(case, tmp_path / str(pair[1]), stages=["modes"], quiet=True)
        summary = {o.name: o.result.summary for o in outcomes}["modes"]
        omega = 2 * math.pi * np.array(summary["frequencies_hz"])
        zeta = np.array(summary["damping_ratios"])
        a, b = summary["rayleigh_alpha"], summary["rayleigh_beta"]
        np.testing.assert_allclose(zeta, a / (2 * omega) + b * omega / 2, rtol=1e-12)
        model = build_beam_model(case, case_skeleton(case, wing_lattice(case)))
        assert rayleigh_of(model, 0.02, tuple(pair)) == pytest.approx((a, b), rel=1e-12)
        second_bending = int(np.argmin(np.abs(omega / omega[0] - 6.27)))
        warned = [w for w in summary.get("warnings", []) if w.startswith("Rayleigh damping")]
        if pair == [1, 2]:
            assert zeta[:2] == pytest.approx([0.02, 0.02], rel=1e-9)
            assert zeta[second_bending] == pytest.approx(0.02 * (1 / 6.27 + 6.27) / 2, rel=0.01)
            assert len(warned) == 1 and "share a frequency" in warned[0]
            assert "structure.damping_modes = [1, 3] sets it at the next distinct frequency" in warned[0]
        else:
            assert omega[2] / omega[0] == pytest.approx(6.27, rel=0.01)  # mode 3: the second bending
            assert zeta[[0, 2]] == pytest.approx([0.02, 0.02], rel=1e-9)
            assert zeta[:3].max() <= 0.02 * (1 + 1e-9) and not warned


def test_a_wing_pair_heavier_than_the_vehicle_is_warned_of(tmp_path):
    """A rod's diameter given in millimetres (3 for 3 mm, a user's trial: a 5836 kg wing pair on a 0.1 kg vehicle
    ran to the end without a word): the geometry stage warns, naming vehicle.mass and the masses it found; the
    spar of 1 mm is silent."""
    def warnings(case):
        outcomes = run_pipeline(case, tmp_path / str(id(case)), stages=["geometry"], quiet=True)
        return outcomes[-1].result.summary.get("warnings", [])

    heavy = _spar_case()
    data = heavy.model_dump()
    data["structure"]["rods"][0]["section"]["diameter"] = 3.0
    warned = warnings(parse_case(data))
    assert len(warned) == 1 and "exceeds the vehicle's, vehicle.mass" in warned[0] and "rods" in warned[0]
    assert warnings(_spar_case()) == []


def test_repeated_frequencies_and_the_spinning_modes_pairing(tmp_path):
    """A repeated frequency's modes are any basis of one eigenspace, so the stage names them (degenerate_modes) and
    gives them in the basis the flapping's spin splits (structure.modal.split_degenerate): on the bundled flexible
    wing with its skin on the nodes two battens' local modes share 34.911077 Hz (3e-11 apart), and a structural
    dynamicist's trial found the solver's basis splitting their effective masses 0.00912 / 0.10555 against an
    independent 0.11467 / 0; in the spin's basis they are 0.11467 and 0 (to 1e-6), the sum as before. Each
    frequency with the flapping's stiffening is that of the spinning mode most like it (mass-weighted MAC, every
    pair's above 0.99 here): the round spar's pair splits into the bending in the plane of rotation (Southwell's
    1.193 - 1) and along the hinge axis (1.193), in that order."""
    data = tomllib.loads((CASES / "flexible-wing-modes.toml").read_text())
    data["structure"]["skin_mass"] = "nodes"
    outcomes = run_pipeline(parse_case(data, CASES / "flexible-wing-modes.toml"), tmp_path, stages=["modes"],
                            quiet=True)
    summary = {o.name: o.result.summary for o in outcomes}["modes"]
    f = np.array(summary["frequencies_hz"])
    assert summary["degenerate_modes"] == [[3, 4]]
    assert abs(f[3] - f[2]) <= 1e-6 * f[3] and abs(f[2] - 34.911077) < 1e-5
    share = np.array(summary["effective_mass_fraction_z"])
    assert abs(share[2] - 0.11467) < 5e-5 and share[3] < 1e-6  # the independent value's digits
    assert min(summary["flapping_pair_mac"]) > 0.99
    single = run_pipeline(_spar_case(), tmp_path / "single", stages=["modes"], quiet=True)
    one = {o.name: o.result.summary for o in single}["modes"]
    assert one["degenerate_modes"][0] == [1, 2] and min(one["flapping_pair_mac"][:2]) > 0.99
    spin2 = (one["flapping_rms_rate"] / (2 * math.pi)) ** 2
    f0 = one["frequencies_hz"][0]
    southwell = (np.asarray(one["frequencies_flapping_hz"][:2]) ** 2 - f0**2) / spin2
    assert list(southwell) == pytest.approx([0.193, 1.193], abs=5e-3)

@pytest.mark.parametrize("orientation, message", [([0.0, 0.0, 0.0], "points nowhere"),
                                                  ([0.0, 2.0, 0.0], "runs along the rod's segment from point 0 to 1")])
def test_a_rod_orientation_along_the_rod_is_refused(orientation, message):
    """An orientation of zero or along a segment fixes no section axes: the element frames took global X instead,
    silently (a hostile-file trial: a rectangle strip's second mode moved from 20.20 to 18.72 Hz); refused with the
    rod's key."""
    rod = {"name": "spar", "points": [[0.0, 0.0, 0.0], [0.0, L, 0.0]], "elements": 4, "orientation": orientation,
           "section": {"shape": "circular", "diameter": D}, "material": {"E": E, "G": G, "density": RHO}}
    with pytest.raises(UserError, match=rf"structure.rods.0.*{message}"):
        _spar_case(rods=[rod])


def test_a_torsion_mode_is_drawn_at_the_scale_of_its_rotation_not_of_its_round_off():
    """The drawings' scale takes the rotations (at half a root chord from the node) beside the translations: a straight
    spar's torsion mode, whose translations are round-off, is drawn still (its ticks turn), not as that round-off
    blown up to 10 % of the semi-span (a user's trial saw a wavy "bending")."""
    from fsi.stages.modes import _scale

    shape = np.zeros((5, 6))
    shape[:, 3:6] = np.outer(np.linspace(0.0, 1.0, 5), [0.0, 2.0, 0.0])  # twist about y, growing outboard
    shape[:, :3] = 1e-13 * np.random.default_rng(0).standard_normal((5, 3))
    scale = _scale(shape, semi_span=0.25, arm=0.04)
    assert scale == pytest.approx(0.1 * 0.25 / (0.04 * 2.0))
    assert np.abs(scale * shape[:, :3]).max() < 1e-12  # the round-off stays round-off
    bending = np.zeros((5, 6))
    bending[:, 2] = np.linspace(0.0, 3.0, 5)
    bending[:, 3] = np.linspace(0.0, 1.0, 5)  # its slope
    assert _scale(bending, semi_span=0.25, arm=0.04) == pytest.approx(0.1 * 0.25 / 3.0)


def test_damping_modes_beyond_the_skeletons_are_refused_naming_the_key(tmp_path):
    """[1, 100] on a skeleton of 3 elements (18 free degrees of freedom) ended in an IndexError (a review): refused,
    naming structure.damping_modes; without damping the key changes nothing and is not in the runs' hashes."""
    from fsi.case import sections_hash
    from fsi.errors import UserError
    from fsi.jobs import FLEXIBLE_SECTIONS

    case = _spar_case(damping=0.02, damping_modes=[1, 100])
    data = case.model_dump()
    data["structure"]["rods"][0]["elements"] = 3
    with pytest.raises(UserError, match=r"structure.damping_modes = \[1, 100\]: the skeleton's 18 free degrees"):
        run_pipeline(parse_case(data), tmp_path, stages=["modes"], quiet=True)
    undamped = [_spar_case(damping=0.0, damping_modes=pair) for pair in ([1, 2], [1, 3])]
    assert len({sections_hash(c, FLEXIBLE_SECTIONS) for c in undamped}) == 1
    damped = [_spar_case(damping=0.02, damping_modes=pair) for pair in ([1, 2], [1, 3])]
    assert len({sections_hash(c, FLEXIBLE_SECTIONS) for c in damped}) == 2


def test_a_mode_near_the_flapping_frequency_is_warned_of(tmp_path):
    """A designer's trial: a soft wing's first mode at 1.06 times its flapping frequency failed its coupled run (the
    skeleton turning by 342 degrees) with no word of the resonance. The modes stage now warns of a mode within 1.25
    times the flapping frequency (in the flapping frame); the bundled case at its own frequency has none."""
    data = tomllib.loads((CASES / "flexible-wing-modes.toml").read_text())
    run_pipeline(parse_case(data, CASES / "flexible-wing-modes.toml"), tmp_path / "own", stages=["modes"], quiet=True)
    name = data["case"]["name"]
    summary = json.loads((tmp_path / "own" / name / "modes" / "summary.json").read_text())
    assert not any("near resonance" in w for w in summary.get("warnings", []))
    f1 = summary["frequencies_flapping_hz"][0]
    data["kinematics"]["frequency_hz"] = f1 / 1.05  # the frame's rate moves f1 a little: recomputed below
    run_pipeline(parse_case(data, CASES / "flexible-wing-modes.toml"), tmp_path / "near", stages=["modes"], quiet=True)
    near = json.loads((tmp_path / "near" / name / "modes" / "summary.json").read_text())
    ratio = near["frequencies_flapping_hz"][0] / data["kinematics"]["frequency_hz"]
    assert 0.8 < ratio < 1.25
    assert any(w.startswith("mode 1 lies at") and "near resonance" in w for w in near["warnings"])
