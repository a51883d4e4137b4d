"""Stage `dynamics`: time-domain flight simulation, multi-body (body + massive flapping wings,
with their inertial coupling) and single rigid body (wing mass lumped), issue 5.

Translates the case into the plain model of stability.multibody (no case objects cross into
`stability`), integrates both models from the same initial state under the same loads and
writes

- trajectory.npz: ``t`` [s], ``flap_angle`` [rad], and per model (prefix ``multibody_`` /
  ``single_``) ``position`` (n, 3) [m] inertial, ``euler`` (n, 3) [rad] roll/pitch/yaw,
  ``quaternion`` (n, 4), ``velocity`` (n, 3) body u, v, w [m/s], ``rates`` (n, 3) p, q, r
  [rad/s]; the unprefixed ``position``, ``euler``, ``velocity``, ``rates`` are those of the
  first model run (the multi-body one by default), with its ``euler`` also as ``attitude`` (DESIGN.md §6's name);
- ``multibody_hinge_force`` / ``multibody_hinge_moment`` (n, 2, 3) [N, N m] body axes: what the
  body applies to each wing at its hinge, the moment about the hinge ([dynamics] hinge, mirrored for the left
  wing) (inertia + gravity, plus the wing's own aerodynamic
  load with the quasi-steady model), ``multibody_flap_torque`` (n, 2) [N m] about the flap axis
  in the tip-up sense, ``multibody_hinge_power`` (n,) [W];
- rates.png, position.png, velocity.png (the reference study's Fig. 4 kind);
- summary: ``final_state`` per model, ``differences`` (multi-body minus single body),
  ``cycle_means`` of the last complete cycle, the loads used and solver statistics.
"""

from __future__ import annotations

import math
import time

import numpy as np

from stability.attitude import euler_to_quat, quat_to_dcm
from stability.load_table import LoadTable
from stability.loads import ZeroLoads
from stability.multibody import (
    MultibodyModel,
    RigidBody,
    inertia_tensor,
    initial_state,
    mirrored_pair,
    hinge_history,
    invariants,
    momentum_matched_state,
    simulate,
)
from stability.quasi_steady import QuasiSteadyLoads, Strips
from stability.wing_motion import Constant

from ..builders import wing_kinematics
from ..tables import read_load_table
from ..errors import StageError
from ..plausibility import dynamics_mass_note
from ..store import pyplot, save_figure, write_npz
from .base import Stage, StageContext

EVALUATIONS_PER_CYCLE = 200_000
"""Bound on the integrator's evaluations of the equations per flapping cycle of the flight (the bundled cases
need about 2,000): a run whose step size collapses stops with a message instead of running for hours."""


def build_model(case) -> tuple[MultibodyModel, np.ndarray]:
    """The multi-body model and where its wing-frame origin lies in the wing frame of [dynamics] (from the root
    leading edge, the hinge).

    The wing frame of stability.wing_motion turns about its origin: flapping about the body x axis, the sweep
    about z, feathering about the frame's own y axis, so the origin must lie on both the flap axis and the
    feathering axis. The wing sweeps by Lambda about the hinge and feathers about its swept spanwise axis through
    the point x_a ([kinematics] pitch_axis_chord_fraction of the root chord) behind the root leading edge:
    X = h + R_x R_z(Lambda) [a + R_y (X_w - a)], a = (x_a, 0, 0). The two axes meet at h + (x_a / cos Lambda, 0, 0)
    in body axes, the wing-frame point d = x_a (1, -tan Lambda, 0) from the root leading edge (right wing), and
    X = O + R_x R_z R_y (X_w - d) for every flap and feathering angle; the wing CG and the strips are given from
    there. Without sweep both are (x_a, 0, 0).
    """
    d, law = case.dynamics, wing_kinematics(case)
    origin = np.array([law.pitch_axis_x / math.cos(d.sweep), 0.0, 0.0])  # from the hinge, body axes
    offset = law.pitch_axis_x * np.array([1.0, -math.tan(d.sweep), 0.0])  # the same point in the wing frame
    body = RigidBody(d.body_mass, inertia_tensor(*d.body_inertia, *d.body_inertia_products))
    wings = mirrored_pair(d.wing_mass, inertia_tensor(*d.wing_inertia, *d.wing_inertia_products),
                          np.asarray(d.hinge) + origin, np.asarray(d.wing_cg) - offset,
                          law.flap, sweep=Constant(d.sweep), pitch=law.pitch)
    return MultibodyModel(body, wings, case.flight.gravity), offset


def quasi_steady_strips(case, offset: np.ndarray) -> Strips:
    """Blade-element strips of the right wing from the [wing] planform, in the wing frame of the model (from its
    origin, ``offset`` from the root leading edge: :func:`build_model`): each strip's mean chord and its area-weighted
    quarter chord (cfd.geometry.planform_strips: the strips' areas sum to the planform's)."""
    from cfd.geometry import planform_strips

    w = case.wing
    planform = w.mesh_outline if w.planform == "mesh" else w.planform
    n = case.dynamics.strips
    eta_edges = np.linspace(0.0, 1.0, n + 1)
    chord, x_quarter = planform_strips(planform, eta_edges, w.root_chord)
    le = x_quarter + 0.25 * chord
    return Strips.from_edges(eta_edges * w.semi_span - offset[1], le - offset[0], le - chord - offset[0])


def build_loads(case, offset):
    d = case.dynamics
    if d.loads == "none":
        return ZeroLoads(), {"source": "none"}
    if d.loads == "table":
        phase, table = read_load_table(case)
        loads = LoadTable(phase, table, case.kinematics.frequency_hz, math.radians(d.table_phase_shift_deg),
                          np.asarray(d.table_moment_reference, float))
        F, M = loads.mean()
        return loads, {"source": "table", "file": d.load_table, "rows": int(phase.size),
                       "phase_shift_deg": d.table_phase_shift_deg,
                       "mean": {"X": F[0], "Y": F[1], "Z": F[2], "L": M[0], "M": M[1], "N": M[2]}}
    loads = QuasiSteadyLoads(quasi_steady_strips(case, offset), case.flight.air_density, d.lift_slope, d.cd0, d.cd90,
                             case.drag.body_drag_area if case.drag.enabled else 0.0)
    return loads, {"source": "quasi-steady", "strips": d.strips, "lift_slope": d.lift_slope, "cd0": d.cd0, "cd90": d.cd90,
                   "body_drag_area": loads.body_drag_area}


def initial_vector(case) -> np.ndarray:
    d = case.dynamics
    q = euler_to_quat(d.roll, d.pitch, d.yaw)
    if d.initial_velocity is not None:
        v = np.asarray(d.initial_velocity, float)
    else:
        # flight.velocity along the horizontal: body components C^T [U, 0, 0]
        v = quat_to_dcm(q).T @ np.array([case.flight.velocity, 0.0, 0.0])
    return initial_state([0.0, 0.0, -d.altitude], q, v, np.radians(d.initial_rates_deg))


def _angle_difference(a, b):
    """a - b [rad] wrapped to (-pi, pi]: a yaw of 179 deg against -179 deg differs by -2 deg, not 358."""
    return np.pi - np.mod(np.pi - (np.asarray(a) - np.asarray(b)), 2.0 * np.pi)


def _state_dict(t, position, euler, velocity, rates) -> dict:
    return {"t": float(t), "position": list(map(float, position)), "altitude": float(-position[2]),
            "euler_deg": list(map(float, np.degrees(euler))), "velocity": list(map(float, velocity)),
            "rates_deg": list(map(float, np.degrees(rates)))}


def _min_span(axes, span):
    """Give each axis at least `span` of y range, so that rounding noise (e.g. 1e-14 m of
    lateral drift in symmetric flight) is drawn as the flat line it is."""
    for ax in axes:
        lo, hi = ax.get_ylim()
        if hi - lo < span:
            mid = 0.5 * (lo + hi)
            ax.set_ylim(mid - 0.5 * span, mid + 0.5 * span)


def _plots(ctx, t, runs, f):
    plt = pyplot()

    styles = {"multibody": dict(color="C0", lw=1.2, label="multi-body"), "single": dict(color="C3", lw=1.0, ls="--", label="single body")}

    def three_components(series, labels, title, min_span, filename):
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for name, tr in runs.items():
            for ax, k, lab in zip(axes, range(3), labels):
                ax.plot(t, series(tr)[:, k], **styles[name])
                ax.set_ylabel(lab)
        axes[0].legend(loc="best")
        axes[0].set_title(title)
        axes[-1].set_xlabel("t [s]")
        _min_span(axes, min_span)
        save_figure(fig, ctx.dir / filename)

    name = ctx.case.case.name
    three_components(lambda tr: np.degrees(tr.omega), ("p [deg/s]", "q [deg/s]", "r [deg/s]"),
                     f"{name}: body angular rates", 1.0, "rates.png")
    three_components(lambda tr: np.degrees(tr.euler), ("roll phi [deg]", "pitch theta [deg]", "yaw psi [deg]"),
                     f"{name}: attitude of the body (Euler angles, z-y-x)", 0.1, "attitude.png")
    three_components(lambda tr: tr.position, ("x (north) [m]", "y (east) [m]", "z (down) [m]"),
                     f"{name}: position of the body CG, inertial frame (z down: climbing is z decreasing)", 0.01,
                     "position.png")

    fig, axes = plt.subplots(4, 1, figsize=(7, 8.5), sharex=True)
    for name, tr in runs.items():
        v_inertial = np.einsum("nij,nj->ni", _dcms(tr.quaternion), tr.velocity)
        axes[0].plot(t, v_inertial[:, 0], **styles[name])
        for ax, k, lab in zip(axes[1:], range(3), ("u", "v", "w")):
            ax.plot(t, tr.velocity[:, k], **styles[name])
            ax.set_ylabel(f"{lab} [m/s]")
    axes[0].set_ylabel("Vx inertial [m/s]")
    axes[0].legend(loc="best")
    axes[0].set_title(f"{name}: velocity of the body CG (flapping {f:g} Hz)")
    axes[-1].set_xlabel("t [s]")
    _min_span(axes, 0.01)
    save_figure(fig, ctx.dir / "velocity.png")


def _dcms(q):

    return np.array([quat_to_dcm(qi) for qi in q])


def run(ctx: StageContext) -> dict:
    case = ctx.case
    d = case.dynamics
    f = case.kinematics.frequency_hz
    model, offset = build_model(case)
    loads, load_info = build_loads(case, offset)
    y0 = initial_vector(case)
    y0_multi = momentum_matched_state(model, y0) if d.initial_motion_of == "vehicle" else y0
    n = max(2, int(round(d.duration * f * d.samples_per_cycle)) + 1)
    t_eval = np.linspace(0.0, d.duration, n)
    mass_note = dynamics_mass_note(case, model.total_mass)
    if mass_note:
        ctx.warn(mass_note)

    runs, stats = {}, {}
    cycles = d.duration * case.kinematics.frequency_hz
    for name in d.models:
        ctx.log(f"integrating the {name} model over {d.duration:g} s ({d.method}, rtol {d.rtol:g})")
        start = time.perf_counter()
        try:
            runs[name] = simulate(model, y0_multi if name == "multibody" else y0, d.duration, loads, single_body=(name == "single"), t_eval=t_eval,
                                  method=d.method, rtol=d.rtol, atol=d.atol,
                                  max_evaluations=int(EVALUATIONS_PER_CYCLE * max(1.0, cycles)))
        except RuntimeError as error:
            raise StageError(f"dynamics: the {name} model: {error}") from None
        stats[name] = {"nfev": int(runs[name].nfev), "wall_time_s": time.perf_counter() - start}

    motion = model.wings[0].motion  # the right wing's; the left wing's mirrors it
    arrays = {"t": t_eval, **{f"{name}_angle": np.array([law.evaluate(t)[0] for t in t_eval]) for name, law in
                              (("flap", motion.flap), ("sweep", motion.sweep), ("feathering", motion.pitch))}}
    for i, (name, tr) in enumerate(runs.items()):
        block = {"position": tr.position, "euler": tr.euler, "quaternion": tr.quaternion,
                 "velocity": tr.velocity, "rates": tr.omega}
        for key, value in block.items():
            arrays[f"{name}_{key}"] = value
            if i == 0:
                arrays[key] = value
    if "multibody" in runs:
        # the whole system's momenta, CG and energy (stability.multibody.invariants), to check a run's balances by
        # (a verification trial had to rebuild the wings' kinematics outside the tool for them)
        tr = runs["multibody"]
        system = [invariants(model, t, tr.state(k)) for k, t in enumerate(tr.t)]
        arrays.update(multibody_system_cg=np.array([s.cg for s in system]),
                      multibody_momentum=np.array([s.momentum for s in system]),
                      multibody_angular_momentum=np.array([s.angular_momentum for s in system]),
                      multibody_kinetic_energy=np.array([s.kinetic_energy for s in system]))
    hinge = None
    if "multibody" in runs and model.wings:
        Fh, Mh, power = hinge_history(model, runs["multibody"], loads)
        sides = np.array([w.motion.side for w in model.wings], float)
        # hinge_history's moments are about the model's wing origins, where the flap and feathering axes meet
        # (build_model), x_a / cos(sweep) behind the case's hinge: moved to the hinge, M_h = M_o + (o - h) x F
        # (the flap torque and the power are the same about either point, both on the flap axis)
        hinges = np.asarray(d.hinge, float)[None, :] * np.column_stack([np.ones_like(sides), sides, np.ones_like(sides)])
        arms = np.array([w.hinge for w in model.wings], float) - hinges
        Mh = Mh + np.cross(arms[None, :, :], Fh)
        flap_torque = -sides[None, :] * Mh[:, :, 0]      # about the flap axis, in the +phi (tip-up) sense
        arrays.update(multibody_hinge_force=Fh, multibody_hinge_moment=Mh, multibody_flap_torque=flap_torque,
                      multibody_hinge_power=power)
        hinge = {"includes_wing_aerodynamics": hasattr(loads, "wing_loads"),
                 "peak_flap_torque": float(np.abs(flap_torque).max()), "flap_torque_unit": "N m (per wing)",
                 "peak_power": float(np.abs(power).max()), "power_unit": "W (both wings)"}
    arrays["attitude"] = arrays["euler"]  # DESIGN.md §6: trajectory.npz has t, position, attitude, velocities, rates
    write_npz(ctx.dir / "trajectory.npz", **arrays)
    _plots(ctx, t_eval, runs, f)

    final = {name: _state_dict(tr.t[-1], tr.position[-1], tr.euler[-1], tr.velocity[-1], tr.omega[-1])
             for name, tr in runs.items()}
    # cycle means over the last complete flap cycle
    period = 1.0 / f
    start = (math.floor(d.duration / period + 1e-9) - 1) * period
    # one sample per phase: the cycle's end point is the next cycle's start
    last = (t_eval >= start - 1e-12) & (t_eval < start + period - 1e-9 * period)
    means = {}
    if hinge is not None and d.duration >= period:
        if d.loads != "table":  # the quasi-steady loads' on each wing, or none (a vacuum)
            hinge["mean_power_last_cycle"] = float(arrays["multibody_hinge_power"][last].mean())
        else:
            # a table's loads act on the body: the hinges then carry no aerodynamic work, and their power's mean is
            # the work of the body's own acceleration on the wings (a trial read -0.24 W on the bundled table case,
            # +2.5 W with its quasi-steady loads), no actuator power
            hinge["mean_power_last_cycle"] = None
            hinge["mean_power_note"] = ("none: the load table acts on the body, so the hinges carry the wings' "
                                        "inertia and weight alone; give loads = 'quasi-steady' for an actuator power")
    if d.duration < period:  # a user's trial found cycle_means {} without a word
        ctx.warn(f"dynamics.duration = {d.duration:g} s is shorter than a flap cycle ({period:g} s at "
                 f"{f:g} Hz): no cycle means (cycle_means is empty)")
    else:
        for name, tr in runs.items():
            means[name] = {"velocity": list(map(float, tr.velocity[last].mean(axis=0))),
                           "rates_deg": list(map(float, np.degrees(tr.omega[last].mean(axis=0)))),
                           "rates_amplitude_deg": list(map(float, np.degrees(np.ptp(tr.omega[last], axis=0) / 2)))}
    summary = {
        "models": list(runs),
        "duration": d.duration,
        "flap_frequency_hz": f,
        "mass": {"body": model.body.mass, "wing": d.wing_mass, "total": model.total_mass,
                 "wing_fraction": 2 * d.wing_mass / model.total_mass},
        "initial_state": _state_dict(0.0, y0[:3], np.radians([d.roll_deg, d.pitch_deg, d.yaw_deg]), y0[7:10], y0[10:13]),
        "initial_motion_of": d.initial_motion_of,
        "initial_body_state_multibody": _state_dict(0.0, y0_multi[:3], np.radians([d.roll_deg, d.pitch_deg, d.yaw_deg]),
                                                    y0_multi[7:10], y0_multi[10:13]),
        "final_state": final,
        "cycle_means": means,
        "loads": load_info,
        "hinge": hinge,
        "solver": {"method": d.method, "rtol": d.rtol, "atol": d.atol, **{k: v for k, v in stats.items()}},
    }
    if "multibody" in runs and "single" in runs:
        a, b = runs["multibody"], runs["single"]
        summary["differences"] = {
            "final_position": list(map(float, a.position[-1] - b.position[-1])),
            "final_euler_deg": list(map(float, np.degrees(_angle_difference(a.euler[-1], b.euler[-1])))),
            "final_velocity": list(map(float, a.velocity[-1] - b.velocity[-1])),
            "final_rates_deg": list(map(float, np.degrees(a.omega[-1] - b.omega[-1]))),
            "max_position": float(np.abs(a.position - b.position).max()),
            "max_euler_deg": float(np.degrees(np.abs(_angle_difference(a.euler, b.euler)).max())),
            "max_velocity": float(np.abs(a.velocity - b.velocity).max()),
            "max_rates_deg": float(np.degrees(np.abs(a.omega - b.omega).max())),
            "rms_rates_deg": list(map(float, np.degrees(np.sqrt(((a.omega - b.omega) ** 2).mean(axis=0))))),
        }
    return summary


STAGE = Stage(
    name="dynamics",
    # the keys it takes, no more: [flight] angle_of_attack_deg is the aero runs' (the body starts at pitch_deg with
    # the flight speed along the horizontal, or at [dynamics] initial_velocity), and editing it re-ran this stage
    reads=("dynamics", "flight.velocity", "flight.air_density", "flight.gravity", "vehicle.mass", "kinematics", "wing",
           "drag.enabled", "drag.body_drag_area"),
    needs=(),
    # 2: sweep_deg > 0 now takes the tips aft, as documented (it took them forward); 3: attitude; 4: a swept wing
    # feathering about an axis behind its leading edge turns about its hinge (build_model), Euler differences wrapped
    version="8",  # 5: a table's loads integrated between its spline knots (stability.multibody.simulate); the hinge
    # moment about the case's hinge, not the model's wing origin; 6: the strips' exact mean chords and quarter chords;
    # 7: a flight shorter than a flap cycle warned of; 8: the system's CG, momenta and energy, the sweep and
    # feathering angles in trajectory.npz, and no mean hinge power from a table's loads
    func=run,
    applies=lambda case: case.dynamics is not None,
    requirement="a [dynamics] section",
)
