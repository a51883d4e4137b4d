"""Stage `modes`: natural modes of the wing skeleton (Timoshenko beams, the skin's mass as [structure] skin_mass says).

Reads the skeleton meshed by the geometry stage (geometry/skeleton.npz), turns
the case's rod sections and materials into element properties, clamps the
root nodes (the hinge, driven by the prescribed flapping) and solves
K phi = omega^2 M phi (structure.modal).

Writes
- summary.json: frequencies_hz (ascending), each mode's frequency with the centrifugal
  stiffening/softening of a steady rotation about the hinge axis at the RMS
  flapping rate (frequencies_flapping_hz, in the modes' order: the spinning mode paired with each by the
  mass-weighted MAC, structure.modal.paired_modes, so not always ascending; a quasi-steady indicator, Coriolis
  left out; signed, negative = softened to static instability; flapping_pair_mac each pair's MAC, warned of below
  PAIR_MAC_MIN), degenerate_modes (the groups of mode numbers, 1-based, that share one repeated frequency: any basis
  of one eigenspace is theirs, and they are given in the one the spin splits, structure.modal.split_degenerate, so
  their shapes and effective masses follow the flapping structure; the groups' sums do not depend on it), mass
  (one wing: rods + skin + lumped, kg),
  skin_mass (kg) and lumped_mass (on the nodes: [structure] lumped_masses, and the skin with "nodes"), dof
  (free DOFs), effective-mass fractions of the flapping (z) direction, and the
  Rayleigh coefficients of the damping ratio at [structure] damping_modes;
- modes.h5: frequencies, mass-normalised mode shapes (mode, node, 6) in the
  wing frame [m/sqrt(kg), rad/sqrt(kg)], nodes, elements, participation;
- vtk/mode_<k>.vtu (first modes, right wing, body axes at zero flapping, a
  `displacement` field scaled so that the largest motion of a node, or of a
  point half a root chord from it, is 10 % of the semi-span: Warp By Vector in
  ParaView; `rotation` unscaled) and vtk/modes.pvd (the modes as a sequence);
- modes.png: the first mode shapes.
"""

from __future__ import annotations

import math

import numpy as np

from structure.frame import FrameState, frame_operators
from structure.modal import Modes, degenerate_groups, paired_modes, participation, solve_modes, split_degenerate
from structure.model import BeamModel, rayleigh_ratios

from ..builders import build_beam_model, load_skeleton, wing_kinematics
from ..errors import StageError
from ..fsi_runs import rayleigh_of, rayleigh_warning
from ..store import pyplot, save_figure, write_h5, write_pvd, write_vtu
from .base import Stage, StageContext

PAIR_MAC_MIN = 0.8
"""A mode whose spinning partner's MAC is below this is warned of (frequencies_flapping_hz)."""

VTK_MODES = 6
"""Mode shapes written as ParaView files and drawn in modes.png."""


RESONANCE_RATIO = 1.25
"""A mode whose frequency in the flapping frame lies within this factor of the flapping frequency, or of twice it, is
warned of."""


def run(ctx: StageContext) -> dict:
    case = ctx.case
    skeleton = load_skeleton(ctx.inputs["geometry"].path("skeleton.npz"))
    model = build_beam_model(case, skeleton, warn=ctx.warn)
    nf = model.free.size
    count = min(case.structure.modes, nf)
    ctx.log(f"{model.n_nodes} nodes, {len(model.elements)} elements, {nf} free DOFs: {count} modes")
    try:
        modes = solve_modes(model.K_free, model.M_free, count)
    except Exception as error:  # a singular pencil: e.g. a rod not connected to the root
        raise StageError(f"modes: the eigen-solution failed ({error}); is every rod connected to the root, and every "
                         "lumped mass near the rods?") from error
    if np.any(modes.eigenvalues <= 0):
        raise StageError("modes: a zero-frequency mode: part of the skeleton is not connected to the clamped root")
    omega = modes.omega

    # frequencies with the centrifugal stiffening/softening of the flapping (rotation about the hinge axis x)
    rate = wing_kinematics(case).flap.rms_rate()
    ops = frame_operators(model)
    spinning = FrameState(np.array([rate, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    spin_stiffness = ops.stiffness(spinning)
    flapping = solve_modes(model.K_free + spin_stiffness, model.M_free, count)
    # a repeated frequency's modes in the basis the spin splits (structure.modal.split_degenerate): the shapes, the
    # effective masses and the pairing are then those of one basis, not the solver's choice
    degenerate = degenerate_groups(omega)
    modes = Modes(modes.eigenvalues, split_degenerate(modes.shapes, degenerate, spin_stiffness))
    shapes_full = np.moveaxis(model.expand(modes.shapes), -1, 0)  # (k, n, 6)
    partner = paired_modes(modes.shapes, flapping.shapes, model.M_free)
    pair_mac = np.einsum("ik,ik->k", modes.shapes, model.M_free @ flapping.shapes[:, partner]) ** 2
    # signed: a negative value is a mode the centrifugal softening has made statically unstable
    flapping_hz = (np.sign(flapping.eigenvalues) * flapping.frequencies_hz)[partner]
    unlike = [i + 1 for i, mac in enumerate(pair_mac) if mac < PAIR_MAC_MIN]
    if unlike:
        ctx.warn(f"mode(s) {unlike}: no spinning mode resembles them (MAC below {PAIR_MAC_MIN:g}): their "
                 "frequencies_flapping_hz pair unlike shapes (the rotation mixes the modes, or the partner lies beyond "
                 "the modes computed: raise structure.modes)")
    if np.any(flapping.eigenvalues < 0):
        ctx.warn("a mode loses its stiffness to the centrifugal softening at the RMS flapping rate (negative frequency in frequencies_flapping_hz)")
    f_flap = float(case.kinematics.frequency_hz)
    seen = set()  # two modes paired with one spinning mode share its frequency: one warning
    for i, f in enumerate(flapping_hz):
        for harmonic in (1, 2):  # the flapping's loads: the lift at f, the inertia and the thrust at 2 f too
            if f > 0.0 and abs(math.log(f / (harmonic * f_flap))) < math.log(RESONANCE_RATIO) and f not in seen:
                seen.add(f)  # a trial's wing at 1.06 times f failed its coupled run without a word of it
                drive = "the flapping frequency" if harmonic == 1 else "twice the flapping frequency"
                ctx.warn(f"mode {i + 1} lies at {f:.4g} Hz in the flapping frame, {f / (harmonic * f_flap):.3g} times "
                         f"{drive} (kinematics.frequency_hz = {f_flap:g}): the flapping drives it near resonance, "
                         "where its response is set by the damping alone (structure.damping) and the coupled run may "
                         "not converge; move the mode (the rods' sections, the skin's mass) or the frequency")

    # Base excitation through the clamped root: the modal force of a rigid acceleration R of every node is
    # Phi^T (M_ff R_f + M_fc R_c), the full mass matrix's with the clamped rows of the shapes zero, and the
    # effective masses are fractions of the whole mass R^T M R. Over the free DOFs alone (M_ff R_f, until 2026-12-24)
    # the consistent mass's coupling to the clamped node was left out and the fractions divided by the free part's
    # mass: a uniform cantilever's first mode read 0.665 on 8 elements and 0.619 on 64 against 0.6131 (a review).
    influence = model.rigid_body_vectors()  # (6n, 6): translations, rotations about the hinge
    shapes_dof = model.expand(modes.shapes).reshape(model.n_dof, -1)  # (6n, k), zero on the clamped DOFs
    gamma, effective = participation(model.M, shapes_dof, influence)
    total_z = float(influence[:, 2] @ (model.M @ influence[:, 2]))
    damping = case.structure.damping
    a, b = (0.0, 0.0)
    if damping > 0 and omega.size >= 2:
        pair = tuple(case.structure.damping_modes)
        a, b = rayleigh_of(model, damping, pair)  # the coupled runs' own, whatever structure.modes counts
        warning = rayleigh_warning(model, case.structure, omega)  # a user's trial: 16 times the ratio at mode 8
        if warning:
            ctx.warn(warning)

    write_h5(
        ctx.dir / "modes.h5",
        {
            "frequencies_hz": modes.frequencies_hz,
            "omega": omega,
            "shapes": shapes_full,
            "nodes": model.nodes,
            "elements": model.elements,
            "clamped_nodes": model.clamped,
            "participation": gamma,
            "effective_mass": effective,
            "frequencies_flapping_hz": flapping_hz,
        },
        attrs={
            "frame": "wing frame of the right wing: x forward, y outboard, z down; origin at the hinge",
            "shapes": "mass-normalised, (mode, node, [ux, uy, uz, rx, ry, rz]) in m/sqrt(kg) and rad/sqrt(kg)",
            "participation": "Gamma = Phi^T M R over every DOF (Phi zero on the clamped ones: base excitation through the "
                             "root), R = unit translations x, y, z and rotations about x, y, z through the hinge; "
                             "effective_mass = Gamma^2 [kg, kg m^2], fractions of R^T M R in summary.json",
        },
    )
    _write_vtk(ctx, model, shapes_full, modes.frequencies_hz)
    _plot(ctx, model, shapes_full, modes.frequencies_hz)

    return {
        "frequencies_hz": [float(f) for f in modes.frequencies_hz],
        "frequencies_flapping_hz": [float(f) for f in flapping_hz],
        "flapping_rms_rate": rate,
        "mass": model.total_mass(),
        "rod_mass": model.rod_mass(),
        "lumped_mass": float(np.sum(model.node_mass)),  # on the nodes: [structure] lumped masses (and the skin with "nodes")
        "skin_mass": float(np.sum(skeleton["skin_mass"])),  # moved with the lattice, or in lumped_mass with "nodes"
        "dof": int(nf),
        "nodes": model.n_nodes,
        "elements": int(len(model.elements)),
        "clamped_nodes": int(model.clamped.size),
        "effective_mass_fraction_z": [float(e) for e in effective[:, 2] / total_z],
        "degenerate_modes": [[i + 1 for i in group] for group in degenerate],
        "flapping_pair_mac": [float(m) for m in pair_mac],
        "damping_ratio": damping,
        "rayleigh_alpha": a,
        "rayleigh_beta": b,
        "damping_ratios": [float(z) for z in rayleigh_ratios(a, b, omega)] if damping > 0 else [0.0] * omega.size,
    }


def _peaks(shape: np.ndarray, arm: float) -> tuple[float, float]:
    """A mode's largest motion of a node (its translations) and of a point ``arm`` [m] from one (its rotations)."""
    return float(np.abs(shape[:, :3]).max()), arm * float(np.abs(shape[:, 3:6]).max())


def _scale(shape: np.ndarray, semi_span: float, arm: float) -> float:
    """The factor that draws a mode's largest motion at 10 % of the semi-span: that of its nodes (translations) or of
    points ``arm`` [m] from them (rotations: half the root chord, where the skin is). By the translations alone a
    straight spar's torsion mode (translations of 2e-13) was drawn as its round-off, a wavy bending (a user's
    trial)."""
    peak = max(_peaks(shape, arm))
    return 0.1 * semi_span / peak if peak > 0 else 1.0


def _scaled(shape: np.ndarray, case) -> np.ndarray:
    """Translations of a mode at the drawing's scale (:func:`_scale`)."""
    return shape[:, :3] * _scale(shape, case.wing.semi_span, 0.5 * case.wing.root_chord)


def _write_vtk(ctx: StageContext, model: BeamModel, shapes: np.ndarray, freqs: np.ndarray) -> None:
    hinge = np.asarray(ctx.case.wing.root_position, float)
    points = model.nodes + hinge
    entries = []
    for k in range(min(VTK_MODES, shapes.shape[0])):
        name = f"mode_{k + 1}.vtu"
        write_vtu(
            ctx.dir / "vtk" / name,
            points,
            [("line", model.elements)],
            point_data={
                "displacement": _scaled(shapes[k], ctx.case),
                "rotation": shapes[k][:, 3:],
                "shape_magnitude": np.linalg.norm(shapes[k][:, :3], axis=1),
            },
            cell_data={"frequency_hz": [np.full(len(model.elements), freqs[k])]},
        )
        entries.append((float(k + 1), name))
    write_pvd(ctx.dir / "vtk" / "modes.pvd", entries)


def _segments(points: np.ndarray, elements: np.ndarray) -> np.ndarray:
    """Element end points interleaved with NaN rows: (3 m, 3), one polyline per element."""
    out = np.full((len(elements), 3, 3), np.nan)
    out[:, 0] = points[elements[:, 0]]
    out[:, 1] = points[elements[:, 1]]
    return out.reshape(-1, 3)


OBLIQUE = (0.5 * math.cos(math.radians(30.0)), 0.5 * math.sin(math.radians(30.0)))
"""(c, s) of the cabinet projection (:func:`_oblique`): the chord drawn at half length, 30 degrees down."""


def _oblique(points: np.ndarray) -> np.ndarray:
    """Cabinet projection of wing-frame points: (y - c x, -z + s x), (c, s) = OBLIQUE = 0.5 (cos 30, sin 30): span
    to the right, up (-z) up, the chord receding down-right (seen from ahead and above)."""
    c, s = OBLIQUE
    return np.column_stack([points[:, 1] - c * points[:, 0], -points[:, 2] + s * points[:, 0]])


def _plot(ctx: StageContext, model: BeamModel, shapes: np.ndarray, freqs: np.ndarray) -> None:
    """Mode shapes in an oblique view (2-D axes: quick to draw), undeformed skeleton in grey."""
    plt = pyplot()

    count = min(VTK_MODES, shapes.shape[0])
    cols = min(3, count)
    rows = (count + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
    x0 = model.nodes
    for k, ax in enumerate(axes.ravel()):
        if k >= count:
            ax.axis("off")
            continue
        half = 0.5 * ctx.case.wing.root_chord
        scale = _scale(shapes[k], ctx.case.wing.semi_span, half)
        x1 = x0 + scale * shapes[k][:, :3]
        for x, style in ((x0, dict(color="0.7", lw=0.8)), (x1, dict(color="C3", lw=1.4))):
            seg = _oblique(_segments(x, model.elements))  # one polyline with breaks: fast to draw
            ax.plot(seg[:, 0], seg[:, 1], **style)
        translation, rotation = _peaks(shapes[k], half)
        if rotation > translation:
            # a mode of the rotations more than of the translations (a torsion): chordwise ticks at the nodes, turned
            # with them, show what the rod's line does not
            arm = np.array([0.25 * ctx.case.wing.root_chord, 0.0, 0.0])
            ends = [x1 + sign * (arm + scale * np.cross(shapes[k][:, 3:6], arm)) for sign in (-1.0, 1.0)]
            ticks = np.full((len(x0), 3, 3), np.nan)
            ticks[:, 0], ticks[:, 1] = ends
            tick = _oblique(ticks.reshape(-1, 3))
            ax.plot(tick[:, 0], tick[:, 1], color="C0", lw=0.6)
        root = _oblique(x0[model.clamped])
        ax.plot(root[:, 0], root[:, 1], "k.", ms=4)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"mode {k + 1}: {freqs[k]:.2f} Hz", fontsize=9)
        ax.tick_params(labelsize=6)
        # oblique: the chord recedes to the right and down, so the axes are not the span and the height alone
        ax.set_xlabel(f"y - {OBLIQUE[0]:.2f} x (span, chord receding) [m]", fontsize=7)
        ax.set_ylabel(f"-z + {OBLIQUE[1]:.2f} x (up) [m]", fontsize=7)
    fig.suptitle(f"{ctx.case.case.name}: natural modes of the wing skeleton (root clamped; grey: undeformed; the "
                 "largest motion of a node or of a point half a root chord from it drawn at 10 % of the semi-span; "
                 "blue, where rotations lead: chordwise ticks turned with the nodes)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, ctx.dir / "modes.png")


STAGE = Stage(
    name="modes",
    reads=("structure", "coupling.mapping", "coupling.rbf_kernel", "coupling.rbf_radius", "coupling.links",
           "kinematics", "wing.root_position", "wing.semi_span"),
    needs=("geometry",),
    # the skeleton alone: a change of the geometry stage's other inputs ([vehicle] mass, the tail) leaves the modes as
    # they are (a contract audit: a new vehicle mass recomputed them)
    uses={"geometry": ("skeleton.npz",)},
    version="8",  # 2: [structure] lumped masses at their own positions (structure.model.attached_masses); 3: the skin
    # moved with the lattice (structure.skin_mass = "interpolated", fsi.builders.skin_masses), skin_mass in the summary;
    # the sections' rotary inertia in the flapping frame (frequencies_flapping_hz); 4: participation over every DOF
    # (base excitation through the root), effective_mass_fraction_z of the whole mass; the skin's mapped masses
    # through the RBF measured in the skeleton's span (coupling.rbf); 5: damping_ratios, the Rayleigh damping's ratio
    # at every mode; 6: frequencies_flapping_hz paired with the modes by MAC (not sorted apart, flapping_pair_mac),
    # degenerate_modes given in the basis the spin splits; 7: Rayleigh damping at structure.damping_modes (a repeated
    # pair warned of), the drawings scaled by the rotations too; 8: a mode near the flapping frequency warned of
    func=run,
    applies=lambda case: case.structure.model == "beam",
    requirement='[structure] model = "beam"',
)
