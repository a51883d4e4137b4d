"""Stage `geometry`: the aerodynamic lattice of the wing pair and the structural skeleton.

Writes lattice.npz (right-wing vertices in the wing frame and the hinge position),
skeleton.npz (beam nodes/elements and skin masses, see structure.skeleton.Skeleton),
vtk/lattice.vtu (panel area and skin mass [m^2, kg]) and vtk/skeleton.vtu (each rod, and the
skin's mass lumped on the nearest node [kg]), both wings in body axes at zero flapping angle,
and plan.png (plan view). The summary's areas, panels and masses are the wing pair's.
"""

from __future__ import annotations

import numpy as np

from cfd.geometry import exact_planform_area, mirror_left, panel_areas, planform_properties, quarter_chord_centre
from structure.skeleton import Skeleton

from ..builders import case_skeleton, rod_mass_per_length, tail_lattice, wing_lattice
from ..store import lattice_cells, pyplot, save_figure, write_npz, write_vtu
from .base import Stage, StageContext


def run(ctx: StageContext) -> dict:
    case = ctx.case
    right = wing_lattice(case)
    left = mirror_left(right)
    hinge = np.asarray(case.wing.root_position, dtype=float)
    hinge_left = hinge * np.array([1.0, -1.0, 1.0])
    props = planform_properties(right)
    areas = panel_areas(right)

    rods = case.structure.rods
    skeleton = None
    structural_mass = 0.0
    if rods:
        arrays = case_skeleton(case, right)
        skeleton = Skeleton(**arrays)
        lengths = skeleton.rod_lengths(len(rods))
        structural_mass = float(sum(L * rod_mass_per_length(r) for L, r in zip(lengths, rods)))
        write_npz(ctx.dir / "skeleton.npz", **arrays)
    skin_mass = float(case.structure.skin_areal_density * areas.sum())
    lumped_mass = float(sum(m.mass for m in case.structure.lumped_masses)) if rods else 0.0

    write_npz(ctx.dir / "lattice.npz", vertices=right, hinge=hinge)
    pair = np.vstack([right.reshape(-1, 3) + hinge, left.reshape(-1, 3) + hinge_left])
    cells = np.vstack([lattice_cells(right, 0), lattice_cells(left, right.shape[0] * right.shape[1])])
    pair_areas = np.concatenate([areas.reshape(-1), panel_areas(left).reshape(-1)])
    write_vtu(ctx.dir / "vtk" / "lattice.vtu", pair, [("quad", cells)],
              cell_data={"area": [pair_areas], "skin_mass": [case.structure.skin_areal_density * pair_areas]})
    if skeleton is not None:
        n = len(skeleton.nodes)
        mirrored = skeleton.nodes * np.array([1.0, -1.0, 1.0])
        write_vtu(
            ctx.dir / "vtk" / "skeleton.vtu",
            np.vstack([skeleton.nodes + hinge, mirrored + hinge_left]),
            [("line", np.vstack([skeleton.elements, skeleton.elements + n]))],
            # the skin's panels lumped on their nearest nodes: the model's skin with skin_mass = "nodes"; with
            # "interpolated" each panel's mass moves with the lattice (lattice.vtu's skin_mass) and this shows where
            # it lies along the skeleton
            point_data={"skin_mass_nearest_node": np.concatenate([skeleton.node_skin_mass] * 2)},
            cell_data={"rod": [np.concatenate([skeleton.element_rod] * 2)]},
        )
    tail = tail_lattice(case)
    _plan_view(ctx, right, left, hinge, hinge_left, skeleton, tail)

    wing_pair = 2.0 * (structural_mass + skin_mass + lumped_mass)
    if wing_pair > case.vehicle.mass:  # a user's trial: a 3 "mm" rod given as 3 (m) made a 5836 kg wing pair
        ctx.warn(f"the wing pair's mass, {wing_pair:.4g} kg (rods {2.0 * structural_mass:.4g}, skin "
                 f"{2.0 * skin_mass:.4g}, lumped {2.0 * lumped_mass:.4g}), exceeds the vehicle's, vehicle.mass = "
                 f"{case.vehicle.mass:g} kg: check the rods' sections, materials and the skin's areal density (SI "
                 "units: m, kg/m^3, kg/m^2)")
    summary = {
        "planform": case.wing.planform,
        "panels": int(2 * areas.size),
        "panels_per_wing": int(areas.size),
        "wing_area": props["wing_area"],
        "exact_planform_area": 2.0 * exact_planform_area(case.wing.planform if case.wing.planform != "mesh" else case.wing.mesh_outline, case.wing.semi_span, case.wing.root_chord),
        "span": props["span"] + 2.0 * abs(hinge[1]),
        "aspect_ratio": (props["span"] + 2.0 * abs(hinge[1])) ** 2 / props["wing_area"],
        "mean_aerodynamic_chord": props["mean_aerodynamic_chord"],
        "nodes": int(len(skeleton.nodes)) if skeleton is not None else 0,
        "elements": int(len(skeleton.elements)) if skeleton is not None else 0,
        "structural_mass": 2.0 * structural_mass,
        "skin_mass": 2.0 * skin_mass,
        "lumped_mass": 2.0 * lumped_mass,
        "wing_mass": wing_pair,
    }
    if tail is not None:
        # tail volume V_H = S_t l_t / (S c): l_t from the wing's quarter-chord centre (at zero flap) to the tail's
        tail_area = float(2.0 * panel_areas(tail).sum())
        arm = float((quarter_chord_centre(right) + hinge)[0] - quarter_chord_centre(tail)[0])
        summary.update(tail_area=tail_area, tail_arm=arm,
                       tail_volume=tail_area * arm / (props["wing_area"] * props["mean_aerodynamic_chord"]))
        write_npz(ctx.dir / "tail.npz", vertices=tail)
    return summary


def _plan_view(ctx, right, left, hinge, hinge_left, skeleton, tail=None) -> None:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    halves = [(right, hinge), (left, hinge_left)]
    if tail is not None:  # body axes already
        halves += [(tail, np.zeros(3)), (mirror_left(tail), np.zeros(3))]
    for vertices, origin in halves:
        v = vertices + origin
        for i in range(v.shape[0]):
            ax.plot(v[i, :, 1], v[i, :, 0], color="0.6", lw=0.5)
        for j in range(v.shape[1]):
            ax.plot(v[:, j, 1], v[:, j, 0], color="0.6", lw=0.5)
    if skeleton is not None:
        for sign, origin in ((1.0, hinge), (-1.0, hinge_left)):
            nodes = skeleton.nodes * np.array([1.0, sign, 1.0]) + origin
            for a, b in skeleton.elements:
                ax.plot(nodes[[a, b], 1], nodes[[a, b], 0], color="C3", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("y (body axes, starboard) [m]")
    ax.set_ylabel("x (body axes, forward) [m]")
    ax.set_title(f"{ctx.case.case.name}: plan view ({right.shape[0] - 1} x {right.shape[1] - 1} panels per wing)")
    save_figure(fig, ctx.dir / "plan.png")


# version 2: skeleton.npz keeps the skin panels (skin_points, skin_mass); 3: the VTK files' skin masses named for
# where they lie; 4: the skin's masses at the panels' quadrature points (cfd.geometry.panel_quadrature), the lumped
# masses in wing_mass (found in a review: a 2 g tip mass pair was left out of the study report's wing mass); 5: a
# warning when the wing pair outweighs the vehicle (vehicle.mass read)
STAGE = Stage(name="geometry", reads=("wing", "tail", "structure.rods", "structure.skin_areal_density",
                                      "structure.lumped_masses", "vehicle.mass"), needs=(), version="5",
              func=run)
