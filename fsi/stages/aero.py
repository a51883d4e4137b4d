"""Stage `aero`: rigid flapping wing pair by the UVLM, run until periodic.

Summary (DESIGN.md §6): mean {X, Y, Z, L, M, N} (whole vehicle, body axes, about the
CG; parasite drag included when [drag] enables it), lift and thrust (wind axes),
periodic, cycle_change, cycles, steps_per_cycle, panels, wake_panels; plus the
parasite part of X and Z and the peak loads of the last cycle.
Files: history.h5 (time, phase, flap angle, forces, moments and per-panel pressure
jump of the right wing over the last cycle; all-step force history), forces.png
(X, Z, M against phase) and, with ``aero.vtk = true``, vtk/aero.pvd (wing pair and wake
over the last cycle, body axes).
"""

from __future__ import annotations

import numpy as np

from cfd.kinematics import wind_axes

from ..aero_runs import run_aero
from ..plots import downstroke_spans, shade_downstroke
from ..store import pyplot, save_figure, write_h5, write_pvd, write_wing_pair_vtu
from .base import Stage, StageContext


def run(ctx: StageContext) -> dict:
    case = ctx.case
    # The total is an upper bound (max_cycles) until the run turns periodic; the first step also compiles the
    # numba kernels when they are not cached yet, which the bar says rather than showing a meaningless ETA.
    bar = ctx.progress(total=case.aero.steps_per_cycle * (case.aero.cycles or case.aero.max_cycles),
                       desc="aero steps (the first compiles the kernels if not cached)")

    def progress(done, total):
        if bar.n == 0:
            bar.set_description("aero steps (at most; ends when periodic)" if not case.aero.cycles else "aero steps")
            bar.reset(total=total)
        bar.update(done - bar.n)

    lattice = np.load(ctx.inputs["geometry"].path("lattice.npz"))["vertices"]
    if case.structure.model == "beam":
        ctx.log("the wing flies rigid here (the reference of the fsi stage, which couples it with its skeleton)")
    try:
        result = run_aero(case, progress=progress, frames=case.aero.vtk, wing_vertices=lattice)
    finally:
        bar.total = bar.n  # periodic before max_cycles: the bar ends full
        bar.refresh()
        bar.close()
    if not result.periodic:
        ctx.warn(result.unperiodic_message(case.aero))
    write_h5(ctx.dir / "history.h5", {
        "time": result.t, "phase": result.phase, "flap_angle": result.flap_angle,
        "forces": result.forces, "moments": result.moments, "delta_p": result.delta_p,
        "lesp": result.lesp, "leading_edge_shed": result.leading_edge_shed,
        "all_steps": {"time": result.all_t, "forces": result.all_forces, "moments": result.all_moments},
    }, attrs={"frame": "body axes, moments about the CG", "units": "s, N, N m, Pa; flap_angle rad (tip up)",
              "delta_p": "right wing (the left is its mirror image), lower minus upper along the panel normal",
              "lesp": "right wing's strips, root to tip: leading-edge suction parameter [-] (cfd.leading_edge)",
              "leading_edge_shed": "right wing's strips: circulation shed at the leading edge in the step [m^2/s]"})
    _plot(ctx, result)
    if case.aero.vtk:
        _write_vtk(ctx, result)
    ctx.log(f"lift {result.lift:.4g} N, net thrust (thrust - drag) {result.thrust:.4g} N after {result.cycles} cycles")
    return {
        **result.summary(),
        "velocity": result.velocity,
        "angle_of_attack_deg": float(np.degrees(result.angle_of_attack)),
        "parasite_mean": result.parasite_mean,
        # wind axes, like "lift" (body -Z differs from the lift by the tilt alpha)
        "peak_lift": float(np.max(result.forces @ wind_axes(result.angle_of_attack)[1])),
        "leading_edge": result.leading_edge(),
    }


def _plot(ctx, result) -> None:
    """The last cycle against its phase: the flap angle, lift and thrust (wind axes), X and Z (body axes) and the
    pitching moment about the CG, each with its cycle mean; the downstroke shaded."""
    plt = pyplot()

    order = np.argsort(result.phase)
    phase = result.phase[order]
    thrust_dir, lift_dir = wind_axes(result.angle_of_attack)
    fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    axes[0].plot(phase, np.degrees(result.flap_angle[order]), color="0.3", label="flap angle (tip up)")
    axes[0].set_ylabel("flap angle [deg]")
    panels = ((axes[1], ((result.forces @ lift_dir, "lift", "C0"), (result.forces @ thrust_dir, "thrust", "C1")),
               "wind axes [N]"),
              (axes[2], ((result.forces[:, 0], "X", "C2"), (result.forces[:, 2], "Z", "C3")), "body axes [N]"),
              (axes[3], ((result.moments[:, 1], "M", "C4"),), "pitching moment [N m]"))
    for ax, series, ylabel in panels:
        for y, name, colour in series:
            ax.plot(phase, y[order], "-o", ms=2, color=colour, label=name)
            ax.axhline(float(np.mean(y)), color=colour, lw=0.8, ls="--", label=f"{name} cycle mean")
        ax.set_ylabel(ylabel)
    shade_downstroke(axes, downstroke_spans(result.phase, result.flap_angle))
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
    axes[-1].set_xlabel("cycle phase t/T")
    axes[0].set_title(f"{ctx.case.case.name}: last of {result.cycles} cycles, about the CG; U = "
                      f"{result.velocity:.4g} m/s, alpha = {np.degrees(result.angle_of_attack):.3g} deg", fontsize=9)
    save_figure(fig, ctx.dir / "forces.png")


def _write_vtk(ctx, result) -> None:
    """Wing pair and tail (pressure jump) and their wakes (ring strength) per step of the last cycle."""
    entries = []
    for n, (t, surfaces) in enumerate(result.frames):
        name = f"aero_{n:04d}.vtu"
        write_wing_pair_vtu(ctx.dir / "vtk" / name, surfaces)
        entries.append((float(t), name))
    write_pvd(ctx.dir / "vtk" / "aero.pvd", entries)


STAGE = Stage(
    name="aero",
    reads=("flight", "vehicle.cg", "wing", "tail", "kinematics", "aero", "drag"),
    needs=("geometry",),
    uses={"geometry": ("lattice.npz",)},
    # 4: the LESP is thin-airfoil theory's A0 of the strip's downwash (cfd.leading_edge), the wake's far field summed in
    # one tree per step; 3: summary.json has cycle_scatter; 2: [vehicle] cg measured from the wing-root leading edge
    # (DESIGN.md §4), not the frame origin
    # 5: the suction efficiency and the shedding strips drop a swept segment's whole in-plane force
    # 7: the LESP's quadrature converges (linear between the collocation points), a strip's shedding authority is
    # compared with its surface's median strip's (cfd.leading_edge, cfd.uvlm)
    # 8: a group's cycle mean is the periodicity test's scale where it exceeds the swing (coupling.periodic)
    # 9: each panel's unsteady term takes its own potential jump (cfd.panel_loads.panel_jump_rate)
    # 10: the moment's periodicity scale not below a tenth of the mean force at the mean chord (coupling.periodic);
    # 11: the right wing's strips' LESP and leading-edge shedding in history.h5 and the summary (leading_edge)
    version="11",  # 6: wake_clearance keeps symmetry-plane vertices on y = 0; a quiet step repeats the sheet's ring
    func=run,
)
