"""Stage `fsi`: the flexible wing pair, UVLM coupled with the beam skeleton until periodic (fsi.fsi_runs).

Applies with ``structure.model = "beam"``. Reads the geometry stage's lattice and skeleton
and the rigid wing's last cycle from the aero stage (the comparison of forces.png and the
summary's ``rigid``).

Summary (DESIGN.md §6): mean {X, Y, Z, L, M, N} (whole vehicle, body axes, about the CG), lift, thrust, periodic,
cycle_change, cycles, steps_per_cycle, panels, wake_panels, coupling_iterations, tip_deflection_amplitude; plus the
scheme, the mean iterations per window, the tip twist amplitude, the largest nodal rotation (``max_rotation_deg``,
its node and its part about that rod's own axis, ``max_rotation_torsion_deg``; with a warning beyond the linear
beam's small rotations, SMALL_ROTATION_DEG), the deformed lattice's sharpest crease between neighbouring panels
over the last cycle (``max_crease_deg``, cfd.geometry.sharpest_crease: beyond 90 the lattice has folded over), the
last cycle's work balance (``energy_per_cycle``: the aerodynamic loads' work on the elastic motion, the flapping
frame's, the structural damping's dissipation [J per cycle] and their imbalance relative to the largest, which a
periodic response makes small: structure.energy) and the rigid wing's figures.

Files: iterations.csv (per step or per cycle: iterations, residual, load change; written
also when the coupling fails), history.h5 (the last cycle: forces, moments, pressure jumps,
nodal displacements and rotations, their rates, the nodal loads from the fluid, tip
deflection and twist, the lattice deflection; the skeleton's nodes and elements),
deflection.png, forces.png, snapshots.png and, with ``aero.vtk = true``, vtk/fsi.pvd (the
deformed wing pair, the wake and the deformed skeleton over the last cycle).
"""

from __future__ import annotations

import math

import numpy as np

from ..builders import build_beam_model, load_skeleton
from ..fsi_runs import (SMALL_ROTATION_DEG, CouplingFailed, FsiRun, largest_crease, largest_rotation, rayleigh_warning,
                        run_fsi)
from ..jobs import FLEXIBLE_SECTIONS
from ..plots import downstroke_spans, shade_downstroke
from ..store import pyplot, save_figure, write_h5, write_pvd, write_text, write_vtu, write_wing_pair_vtu
from .base import Stage, StageContext

SNAPSHOTS = 8
"""Phases of the downstroke drawn in snapshots.png."""


FILM_LINKS = ("; with [coupling] links = \"nodal\" the skin's loads and inertia twist every rod it is linked to, as a "
              "plate's would: a film skin spans between the rods and twists none, links = \"projected\" (a trial's "
              "wing with three 1 mm battens: its first mode 28.4 Hz nodal, 39.6 Hz projected, about 41 Hz by hand, its "
              "coupled lift 0.296 N against 0.565 N; docs/verification.md)")
"""The remedy a rod's large torsion under nodal links adds to the fsi stage's warning."""
FILM_TORSION_DEG = 5.0
"""Within the small-rotation range, a rotation mostly about a rod's own axis above this under nodal links is warned
of with FILM_LINKS."""


def run(ctx: StageContext) -> dict:
    case = ctx.case
    geometry = ctx.inputs["geometry"]
    lattice = np.load(geometry.path("lattice.npz"))["vertices"]
    skeleton = load_skeleton(geometry.path("skeleton.npz"))
    cfg = case.coupling
    bar = ctx.progress(desc=f"fsi steps ({cfg.scheme})")

    def progress(done, total):  # total: the run's own bound on its steps
        bar.total = total
        bar.update(done - bar.n)

    def monitor(log):
        bar.set_postfix_str(f"{log.kind} {log.windows[-1]}: {log.iterations[-1]} it, residual {log.residuals[-1]:.1e}",
                            refresh=False)

    model = build_beam_model(case, skeleton)
    damping = rayleigh_warning(model, case.structure)
    if damping:
        ctx.warn(damping)
    try:
        result = run_fsi(case, skeleton, lattice=lattice, progress=progress, frames=case.aero.vtk, monitor=monitor,
                         model=model)
    except CouplingFailed as error:
        _write_iterations(ctx, error.iterations)
        raise
    finally:
        bar.close()
    _write_iterations(ctx, result.iterations)
    if not result.periodic:
        ctx.warn(result.unperiodic_message(case.aero))
    rigid = _rigid_cycle(ctx)
    _write_history(ctx, result)
    _plot_deflection(ctx, result)
    _plot_forces(ctx, result, rigid)
    _plot_snapshots(ctx, result, lattice)
    if case.aero.vtk:
        _write_vtk(ctx, result)
    rotation, node, torsion = largest_rotation(result.nodal_displacement, result.nodes, result.elements)
    film_torsion = torsion > 0.5 * rotation and case.coupling.links == "nodal" and len(case.structure.rods) > 1
    crease, _ = largest_crease(lattice, result.lattice_deflection)
    if rotation > SMALL_ROTATION_DEG:
        x, y = result.nodes[node, 0], result.nodes[node, 1]
        stiffness = "torsion (GJ)" if torsion > 0.5 * rotation else "bending (EI)"
        ctx.warn(f"the skeleton's largest rotation over the last cycle is {rotation:.3g} deg (node {node}, at x = "
                 f"{x:.3g} m, y = {y:.3g} m in the wing frame; up to {torsion:.3g} deg of it about the rod's own axis), "
                 f"beyond the linear beam's small-rotation range (about {SMALL_ROTATION_DEG:g} deg): the beam and the "
                 f"lattice it moves are first-order in the rotations (1 - cos is "
                 f"{100 * (1 - math.cos(math.radians(rotation))):.2g} % there, and neighbouring panels of the lattice "
                 f"turn up to {crease:.3g} deg apart{': it has folded over' if crease > 90.0 else ''}); stiffen that "
                 f"rod in {stiffness} "
                 "([structure] rods: its section) or read the coupled results as qualitative"
                 + (FILM_LINKS if film_torsion else ""))
    elif film_torsion and rotation > FILM_TORSION_DEG:  # within the linear range, yet the skin twisting its rods
        ctx.warn(f"the skeleton's largest rotation over the last cycle, {rotation:.3g} deg at node {node}, is mostly "
                 f"torsion about the rod's own axis ({torsion:.3g} deg)" + FILM_LINKS)
    ctx.log(f"lift {result.lift:.4g} N, net thrust (thrust - drag) {result.thrust:.4g} N after {result.cycles} cycles, "
            f"{result.coupling_iterations} coupling iterations, tip deflection +-{result.tip_deflection_amplitude:.3g} m")
    aero = ctx.inputs["aero"].summary
    return {
        **result.summary(),
        "coupling_iterations": result.coupling_iterations,
        "tip_deflection_amplitude": result.tip_deflection_amplitude,
        "tip_twist_amplitude_deg": math.degrees(0.5 * float(np.ptp(result.tip_twist))),
        "max_rotation_deg": rotation,
        "max_rotation_node": node,
        "max_rotation_torsion_deg": torsion,
        "max_crease_deg": crease,
        "scheme": result.scheme,
        "acceleration": cfg.acceleration,
        "mean_iterations": result.iterations.mean_iterations(),
        "iterations_per": result.iterations.kind,
        "velocity": result.velocity,
        "angle_of_attack_deg": math.degrees(result.angle_of_attack),
        "parasite_mean": result.parasite_mean,
        "rayleigh_alpha": result.damping[0],
        "rayleigh_beta": result.damping[1],
        "energy_per_cycle": {"aero_work_J": result.energy["external"], "frame_work_J": result.energy["frame"],
                             "damping_dissipation_J": result.energy["damping"],
                             "imbalance": result.energy["imbalance"],
                             # the balance itself [J]: beside works that vanish (a stiff wing) the relative figure is
                             # round-off's and the last cycle's departure from periodicity (a trial: 0.61 at 1000 times
                             # the stiffness, its works 3-7e-6 J)
                             "imbalance_J": result.energy["external"] + result.energy["frame"]
                             - result.energy["damping"]},
        "rigid": {"mean": aero["mean"], "lift": aero["lift"], "thrust": aero["thrust"]},
    }


def _write_iterations(ctx: StageContext, log) -> None:
    """iterations.csv: per step (its sub-iterations and residual; nan for the loose scheme, which does not iterate,
    and for the impulsive start) or per cycle iteration of the periodic scheme (one coupling iteration, the deformation
    change as the residual, the fluid's load change and the structure's cycles to its periodic response)."""
    cycle = log.kind == "cycle"
    lines = ["cycle,iterations,residual,load_change,structure_cycles" if cycle else "step,iterations,residual"]
    for window, iterations, residual, change, structure_cycles in log.rows():
        lines.append(f"{window},{iterations},{residual:.6e},{change:.6e},{structure_cycles}" if cycle
                     else f"{window},{iterations},{residual:.6e}")
    write_text(ctx.dir / "iterations.csv", "\n".join(lines) + "\n")


def _rigid_cycle(ctx: StageContext):
    """(phase, forces, moments) of the aero stage's last cycle, or None without its history."""
    import h5py

    path = ctx.inputs["aero"].path("history.h5")
    if not path.is_file():
        return None
    with h5py.File(path, "r") as f:
        return np.asarray(f["phase"]), np.asarray(f["forces"]), np.asarray(f["moments"])


def _write_history(ctx: StageContext, r: FsiRun) -> None:
    write_h5(ctx.dir / "history.h5", {
        "time": r.t, "phase": r.phase, "flap_angle": r.flap_angle, "forces": r.forces, "moments": r.moments,
        "delta_p": r.delta_p, "nodal_displacement": r.nodal_displacement, "nodal_velocity": r.nodal_velocity,
        "nodal_loads": r.nodal_loads, "tip_deflection": r.tip_deflection, "tip_twist": r.tip_twist,
        "lattice_deflection": r.lattice_deflection, "nodes": r.nodes, "elements": r.elements,
        "all_steps": {"time": r.all_t, "forces": r.all_forces, "moments": r.all_moments},
    }, attrs={
        "frame": "forces, moments: body axes about the CG; nodal arrays, lattice deflection: the right wing's "
                 "wing frame (x forward, y outboard, z down, origin at the hinge)",
        "units": "s, N, N m, Pa; flap_angle rad (tip up); nodal_displacement [ux, uy, uz, rx, ry, rz] in m and rad, nodal_loads N and N m",
        "tip_deflection": f"flapwise deflection of node {r.tip_node} (the tip), positive up, m",
        "tip_twist": "rotation of the tip node about the wing-frame y axis, nose up positive, rad",
        "nodal_loads": "the loads the structure took in the step: the step's own fluid loads with the strong and "
                       "periodic schemes, the step before's with the loose one (staggered)",
        "scheme": r.scheme,
    })


def _plot_deflection(ctx: StageContext, r: FsiRun) -> None:
    plt = pyplot()
    order = np.argsort(r.phase)
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    axes[0].plot(r.phase[order], np.degrees(r.flap_angle[order]), color="0.4")
    axes[0].set_ylabel("flap angle [deg]")
    axes[1].plot(r.phase[order], 1e3 * r.tip_deflection[order], "-o", ms=2)
    axes[1].set_ylabel("tip deflection, up [mm]")
    axes[2].plot(r.phase[order], np.degrees(r.tip_twist[order]), "-o", ms=2, color="C1")
    axes[2].set_ylabel("tip twist, nose up [deg]")
    shade_downstroke(axes, downstroke_spans(r.phase, r.flap_angle))
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("cycle phase t/T")
    axes[0].set_title(f"{ctx.case.case.name}: flexible wing over the last cycle ({r.scheme} coupling)")
    save_figure(fig, ctx.dir / "deflection.png")


def _plot_forces(ctx: StageContext, r: FsiRun, rigid) -> None:
    plt = pyplot()
    order = np.argsort(r.phase)
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    series = ((r.forces[:, 0], 0, "forces", "X [N]"), (r.forces[:, 2], 2, "forces", "Z [N]"),
              (r.moments[:, 1], 1, "moments", "M [N m]"))
    for ax, (y, k, kind, label) in zip(axes, series):
        ax.plot(r.phase[order], y[order], "-o", ms=2, label="flexible")
        if rigid is not None:
            phase, forces, moments = rigid
            o = np.argsort(phase)
            ax.plot(phase[o], (forces if kind == "forces" else moments)[o, k], "--", color="0.4", label="rigid")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    shade_downstroke(axes, downstroke_spans(r.phase, r.flap_angle))
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("cycle phase t/T")
    axes[0].set_title(f"{ctx.case.case.name}: last cycle, body axes about the CG")
    save_figure(fig, ctx.dir / "forces.png")


def downstroke_samples(flap_angle: np.ndarray, count: int = SNAPSHOTS) -> np.ndarray:
    """Indices of ``count`` steps evenly spread over the downstroke (from the highest to the lowest flap angle,
    following the cycle)."""
    n = len(flap_angle)
    top, bottom = int(np.argmax(flap_angle)), int(np.argmin(flap_angle))
    length = (bottom - top) % n or n
    return (top + np.round(np.linspace(0.0, length, count, endpoint=False)).astype(int)) % n


def _plot_snapshots(ctx: StageContext, r: FsiRun, lattice: np.ndarray) -> None:
    """The deformed right wing at phases of the downstroke (body axes, front view and plan view), over the
    rigid wing at the same flap angle (the study's deformation figure)."""
    plt = pyplot()
    from cfd.kinematics import rigid_state

    from ..builders import wing_kinematics

    kin = wing_kinematics(ctx.case)
    picks = downstroke_samples(r.flap_angle)
    fig, axes = plt.subplots(2, len(picks), figsize=(2.1 * len(picks), 4.4), squeeze=False)
    for col, k in enumerate(picks):
        pose = kin.pose(r.t[k])
        rigid, _ = rigid_state(pose, lattice)
        bent, _ = rigid_state(pose, lattice + r.lattice_deflection[k])
        for row, (a, b, xlabel, ylabel) in enumerate(((1, 2, "y [m]", "z (down) [m]"), (1, 0, "y [m]", "x [m]"))):
            ax = axes[row, col]
            for grid, style in ((rigid, dict(color="0.6", lw=0.6, ls="--")), (bent, dict(color="C0", lw=0.9))):
                for i in (0, grid.shape[0] - 1):  # leading and trailing edges
                    ax.plot(grid[i, :, a], grid[i, :, b], **style)
                for j in range(0, grid.shape[1], max(1, grid.shape[1] // 6)):
                    ax.plot(grid[:, j, a], grid[:, j, b], **style)
            if row == 0:
                ax.invert_yaxis()  # z down: up is up on the page
                ax.set_title(f"t/T = {r.phase[k]:.2f}", fontsize=8)
            ax.set_aspect("equal", adjustable="datalim")
            ax.tick_params(labelsize=6)
            if col == 0:
                ax.set_ylabel(ylabel, fontsize=7)
            ax.set_xlabel(xlabel, fontsize=7)
    fig.suptitle(f"{ctx.case.case.name}: deformed wing over the downstroke (blue) and the rigid wing (grey), "
                 f"front view and plan view", fontsize=9)
    fig.tight_layout()
    save_figure(fig, ctx.dir / "snapshots.png")


def _write_vtk(ctx: StageContext, r: FsiRun) -> None:
    """Per step of the last cycle: the deformed wing pair and the tail (pressure jump), the wakes (ring strength)
    and the deformed skeleton of both wings (body axes), with its elastic displacement as point data (body axes,
    the left wing's mirrored)."""
    from cfd.kinematics import rigid_state

    from ..builders import wing_kinematics

    kin = wing_kinematics(ctx.case)
    S = np.array([1.0, -1.0, 1.0])
    entries = []
    for n, (t, surfaces) in enumerate(r.frames):
        name = f"fsi_{n:04d}.vtu"
        write_wing_pair_vtu(ctx.dir / "vtk" / name, surfaces)
        pose = kin.pose(t)
        skeleton, _ = rigid_state(pose, r.nodes + r.nodal_displacement[n, :, :3])
        both = np.vstack([skeleton, skeleton * S])
        elastic = r.nodal_displacement[n, :, :3] @ pose.rotation.T  # wing-frame components to body axes
        k = len(r.nodes)
        write_vtu(ctx.dir / "vtk" / f"skeleton_{n:04d}.vtu", both, [("line", np.vstack([r.elements, r.elements + k]))],
                  point_data={"displacement": np.vstack([elastic, elastic * S])})
        entries.append((float(t), name))
    write_pvd(ctx.dir / "vtk" / "fsi.pvd", entries)
    write_pvd(ctx.dir / "vtk" / "skeleton.pvd", [(t, f"skeleton_{n:04d}.vtu") for n, (t, _) in enumerate(entries)])


STAGE = Stage(
    name="fsi",
    reads=("flight", "vehicle.cg", "wing", "tail", "kinematics", "aero", "drag", "structure.model") + FLEXIBLE_SECTIONS,
    needs=("geometry", "aero"),
    uses={"geometry": ("lattice.npz", "skeleton.npz")},
    # 2: cycle_scatter; 3: as aero 4 (LESP, the wake's far field), the cycle-corrected prediction; 4: the loose
    # scheme's first step takes no loads (not the impulsive start's spike); [structure] lumped masses at their
    # positions (structure.model.attached_masses)
    # 5: the skin moved with the lattice (structure.skin_mass); the sections' rotary inertia in the frame
    # 6: the strong scheme's steps take the air's apparent mass (coupling.added_mass)
    # 7: nodal_loads carry the root chord's loads on its clamped node (coupling.beam.last_loads)
    # 8: as aero 5
    # 9: as aero 6; coincident lattice points move as one bitwise (coupling.transfer); the RBF's distances in
    # the skeleton's span (a single spar: along it, coupling.rbf)
    # 10: IQN-ILS keeps the accepted iterate's column (coupling.acceleration); 11: as aero 7
    # 12: the largest nodal rotation in the summary, with its warning (largest_rotation)
    # 13: the periodic scheme flies each deformation history with its time derivative (coupling.periodic);
    # energy_per_cycle; as aero 8; 14: as aero 9 (and the apparent mass of the strong scheme: cfd.apparent_mass);
    # 15: the lattice's sharpest crease (max_crease_deg); 16: Rayleigh damping at structure.damping_modes, a repeated
    # pair warned of; 17: as aero 10, energy_per_cycle imbalance_J; 18: as aero 11, a rod's torsion under nodal links
    # warned of with links = "projected"
    version="18",
    func=run,
    applies=lambda case: case.structure.model == "beam",
    requirement='[structure] model = "beam"',
)
