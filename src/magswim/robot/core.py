"""Robot-level answers from one tethered solve: swimming speed, efficiency, energy budget and
endurance (:func:`swim`, :func:`swim_many`, :class:`SwimResult`). The physics is in
:mod:`magswim.robot.swimming` and :mod:`magswim.robot.energy`; docs/robot.md derives it."""

from __future__ import annotations

import math
import warnings as _warnings
from dataclasses import dataclass, field, fields, replace
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from ..errors import MagswimWarning
from . import energy as en
from . import swimming as sw

#: the SwimResult fields that are numbers (the variables of :func:`swim_many`'s Dataset), with units
NUMBERS = {
    "frequency_Hz": ("Hz", "spindle frequency f the answer is solved at (the motor's operating point when it cannot reach the command)"),
    "commanded_frequency_Hz": ("Hz", "commanded spindle frequency (drive.frequency or frequency=)"),
    "speed_m_per_s": ("m/s", "steady swimming speed (0 when the motor stalls or there is no thrust)"),
    "speed_body_lengths_per_s": ("1/s", "steady speed in body lengths per second"),
    "thrust_tethered_N": ("N", "mean thrust of the robot held still (U = 0): n_flaps x eq. (9)"),
    "thrust_at_speed_N": ("N", "mean thrust of the robot at the steady speed, Lighthill's w = zeta_t cos + U sin"),
    "drag_at_speed_N": ("N", "drag at the steady speed: body + flaps' own drag (= thrust_at_speed_N)"),
    "drag_body_N": ("N", "body drag 1/2 rho_f C_D A U^2 at the steady speed"),
    "drag_flaps_N": ("N", "the flaps' own drag at the steady speed: friction + flapping"),
    "drag_flap_friction_N": ("N", "laminar (Blasius) friction of the flaps at the steady speed"),
    "drag_flapping_N": ("N", "speed-dependent part of the flaps' eq. (7) force along the axis at the steady speed"),
    "flapping_drag_coefficient_N_s_per_m": ("N*s/m", "dD/dU of the flapping drag at U = 0 (robot)"),
    "body_drag_coefficient": ("1", "C_D used (body.drag_coefficient, or the assumed value when unset)"),
    "thrust_speed_coefficient_N_s2_per_m2": ("N*s^2/m^2", "robot's b2: T(U) = T(0) + b1 U + b2 U^2"),
    "thrust_cross_coefficient_N_s_per_m": ("N*s/m", "robot's b1 (zero for a standing-wave flap; a check)"),
    "mass_kg": ("kg", "robot mass M"),
    "added_mass_kg": ("kg", "surge added mass M_a of the body"),
    "time_to_90_percent_s": ("s", "start-up time from rest to 90 % of the steady speed"),
    "tip_speed_rms_m_per_s": ("m/s", "rms tip velocity of the tethered flap"),
    "advance_ratio": ("1", "steady speed / rms tip velocity (the tethered kinematics hold when small)"),
    "speed_power_limit_m_per_s": ("m/s", "speed at which the flaps' rate of working in Lighthill's theory equals the power they dissipate in the water"),
    "efficiency": ("1", "eq. (13): thrust at speed x speed / mean absorbed power (above 1: not energetically consistent)"),
    "efficiency_peak_torque": ("1", "eq. (13) with the robot's peak MR torque (peak_torque_robot_Nm, flaps moving) x omega as the input power"),
    "efficiency_overall": ("1", "useful power (drag x speed) / electrical power from the battery"),
    "power_absorbed_W": ("W", "mean mechanical power absorbed at the spindle, robot"),
    "power_useful_W": ("W", "drag x speed at the steady speed"),
    "power_motor_electrical_W": ("W", "electrical power of the motor (P_abs / eta_motor + no-load draw)"),
    "power_electronics_W": ("W", "electrical power of the electronics at their duty"),
    "power_electrical_W": ("W", "total electrical power from the battery"),
    "battery_current_A": ("A", "mean battery current"),
    "battery_energy_J": ("J", "battery energy, capacity x nominal voltage"),
    "endurance_s": ("s", "battery energy / electrical power"),
    "recoil_mean_speed_m_per_s": ("m/s", "cycle-mean speed with the instantaneous thrust of every flap, each with its phase delay (surge recoil; computed with transient=True, else nan)"),
    "recoil_speed_amplitude_m_per_s": ("m/s", "half the peak-to-peak surge speed oscillation (transient=True, else nan)"),
}


@dataclass(frozen=True)
class SwimResult:
    """The robot's swimming speed, efficiency and energy budget at one spindle frequency (SI).

    Every number of :data:`NUMBERS` is a field; ``warnings`` (one line each), ``status``
    (``"ok"`` or the tethered solve's status), ``message``, ``stalled`` (from the motor check,
    when available), ``energetically_consistent`` (False when the useful power T(U) U exceeds the
    mean power absorbed at the spindle: eq. (13) above 1, a speed above the power-limited one),
    ``motor_limited`` (True when the motor could not reach the command and the answer is at its
    operating point, ``frequency_Hz``, instead of ``commanded_frequency_Hz``) and, with
    ``transient=True``, ``transient_time_s`` / ``transient_speed_m_per_s`` (the start-up from rest)."""

    design_name: str
    status: str
    message: str
    frequency_Hz: float
    speed_m_per_s: float
    speed_body_lengths_per_s: float
    thrust_tethered_N: float
    thrust_at_speed_N: float
    drag_at_speed_N: float
    drag_body_N: float
    drag_flaps_N: float
    drag_flap_friction_N: float
    drag_flapping_N: float
    flapping_drag_coefficient_N_s_per_m: float
    body_drag_coefficient: float
    thrust_speed_coefficient_N_s2_per_m2: float
    thrust_cross_coefficient_N_s_per_m: float
    mass_kg: float
    added_mass_kg: float
    time_to_90_percent_s: float
    tip_speed_rms_m_per_s: float
    advance_ratio: float
    speed_power_limit_m_per_s: float
    efficiency: float
    efficiency_peak_torque: float
    efficiency_overall: float
    power_absorbed_W: float
    power_useful_W: float
    power_motor_electrical_W: float
    power_electronics_W: float
    power_electrical_W: float
    battery_current_A: float
    battery_energy_J: float
    endurance_s: float
    recoil_mean_speed_m_per_s: float = math.nan
    recoil_speed_amplitude_m_per_s: float = math.nan
    commanded_frequency_Hz: float = math.nan
    warnings: tuple[str, ...] = ()
    stalled: bool = False
    body_drag_assumed: bool = False
    energetically_consistent: bool = True
    motor_limited: bool = False
    transient_time_s: np.ndarray | None = field(default=None, repr=False, compare=False)
    transient_speed_m_per_s: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict[str, Any]:
        """Flat JSON-able dict: every number, status, message, warnings (a list), stalled, and
        the transient as lists when it was computed."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.startswith("transient_"):
                if v is not None:
                    out[f.name] = [float(x) for x in v]
            elif f.name == "warnings":
                out[f.name] = list(v)
            elif isinstance(v, (bool, np.bool_)):
                out[f.name] = bool(v)
            elif isinstance(v, (float, int, np.floating, np.integer)):
                out[f.name] = float(v)
            else:
                out[f.name] = v
        return out

    def summary(self) -> str:
        bl = self.speed_body_lengths_per_s
        head = f"{self.design_name} at {self.frequency_Hz:.4g} Hz"
        if self.motor_limited:
            head += f" (the motor's operating point; commanded {self.commanded_frequency_Hz:g} Hz)"
        lines = [f"{head}: {self.status}",
                 f"  speed {self.speed_m_per_s * 1e3:.4g} mm/s ({bl:.3g} body lengths/s)",
                 f"  thrust tethered {self.thrust_tethered_N * 1e3:.4g} mN, at speed {self.thrust_at_speed_N * 1e3:.4g} mN;"
                 f" drag {self.drag_at_speed_N * 1e3:.4g} mN (C_D = {self.body_drag_coefficient:.4g})",
                 f"  efficiency (eq. 13) {self.efficiency * 100:.3g} %, powers: absorbed {self.power_absorbed_W * 1e3:.4g} mW,"
                 f" electrical {self.power_electrical_W * 1e3:.4g} mW",
                 f"  endurance {self.endurance_s / 60:.4g} min"]
        if not self.energetically_consistent:
            lines.append("  NOT ENERGETICALLY CONSISTENT: the useful power T(U) U exceeds the absorbed power")
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


# ======================================================================== helpers
def tip_kinematics(design, t, z, zdot):
    """(tip velocity [m/s], tip slope tan(theta_T) [-]) from the flap-magnet samples z, z' [m, m/s]
    (the cubic shape of eq. 1, straight beyond the magnet: both are linear in the deflection)."""
    from ..physics.beam import tip_displacement, tip_slope

    der = design.derived
    lam, length = der.magnet_position, design.flap.length
    vel_factor = float(tip_displacement(1.0, lam, length))
    slope_factor = float(tip_slope(1.0, lam))
    z = np.asarray(z, float)
    return np.asarray(zdot, float) * vel_factor, (z - der.rest_position) * slope_factor


def _window(result):
    """(t, z, z') of the result's steady window: the pipeline's samples when at hand, else the
    time series (a loaded result)."""
    s = getattr(result, "_timeseries", None)
    t = getattr(s, "t", None)
    zzd = getattr(s, "zzd", None)
    if t is not None and zzd is not None and len(t) >= 3:
        return np.asarray(t, float), np.asarray(zzd[:, 0], float), np.asarray(zzd[:, 1], float)
    ds = result.timeseries
    if "time" not in ds.dims or ds.sizes["time"] < 3:
        return None
    return ds["time"].values, ds["z"].values, ds["zdot"].values


def body_mass(design) -> float:
    b = design.body
    return b.mass if b.mass is not None else design.fluid.density * b.length * b.width**2


def body_added_mass(design) -> float:
    b = design.body
    k1 = b.added_mass_coefficient if b.added_mass_coefficient is not None else \
        sw.prolate_added_mass_coefficient(b.length / b.width)
    return k1 * design.fluid.density * b.length * b.width**2


def body_drag(design) -> tuple[float, bool]:
    """(C_D, assumed): body.drag_coefficient, or :data:`swimming.ASSUMED_BODY_DRAG` when unset."""
    cd = design.body.drag_coefficient
    return (float(cd), False) if cd is not None else (sw.ASSUMED_BODY_DRAG, True)


def drag_of(design, drag_coefficient: float | None = None, result=None) -> sw.DragLaw:
    """The robot's :class:`swimming.DragLaw`; with a solved ``result`` it includes the flapping
    drag of the flaps' eq. (7) force (from the window's kinematics)."""
    cd = body_drag(design)[0] if drag_coefficient is None else drag_coefficient
    f, b, fl = design.flap, design.body, design.fluid
    flapping = None
    if result is not None:
        win = _window(result)
        if win is not None:
            t, z, zd = win
            _v, slope = tip_kinematics(design, t, z, zd)
            flapping = sw.flapping_drag(t, zd, slope, n_flaps=b.n_flaps, fluid_coefficient=design.derived.fluid_coefficient)
    return sw.drag_law(drag_coefficient=cd, area=b.width**2, fluid_density=fl.density, n_flaps=b.n_flaps,
                       kinematic_viscosity=fl.kinematic_viscosity, flap_length=f.length, flap_width=f.width,
                       flapping=flapping)


def thrust_of(result) -> sw.ThrustLaw:
    """The per-flap thrust law of a solved result (raises :class:`swimming.SwimError` when it has
    no steady window or no thrust)."""
    design = result.design
    win = _window(result)
    if win is None or "thrust_per_flap_N" not in result.scalars:
        raise sw.SwimError(f"{design.name}: the tethered solve has no steady window to take the flap's "
                           f"kinematics from (status {result.status!r}: {result.message})")
    t, z, zd = win
    v, s = tip_kinematics(design, t, z, zd)
    sign = 1.0 if design.thrust.sign == "printed" else -1.0
    return sw.thrust_law(t, v, s, virtual_mass=design.derived.virtual_mass, sign=sign,
                         tethered_thrust=float(result.scalars["thrust_per_flap_N"]))


def _motor_check(design, result, *, without: tuple[str, ...] = (), only: tuple[str, ...] | None = None):
    """The motor check (magswim.analysis.limits.motor_check): (warnings, stalled), with the
    warnings of the kinds ``only`` (all by default) less those of the kinds ``without``
    (``MotorCheck.warning_kinds``)."""
    from ..analysis.limits import motor_check

    chk = motor_check(design, result)
    return tuple(w for w, k in zip(chk.warnings, chk.warning_kinds)
                 if k not in without and (only is None or k in only)), bool(chk.stalled)


#: motor-limited swimming: stop when the solved frequency is within this of its load's operating
#: frequency (relative), after at most MOTOR_ITERATIONS further solves
MOTOR_TOLERANCE = 1e-3
MOTOR_ITERATIONS = 8

def motor_limited_result(design, result, *, engine: str | None = None, simulate=None):
    """(result, commanded frequency [Hz], note or None): the tethered solve at the motor's operating
    point when the motor cannot reach the commanded frequency of ``result``.

    The mean load changes with the spindle speed, so the operating point is the fixed point of
    f -> the operating frequency (:func:`magswim.analysis.limits.motor_check`) of the load solved at
    f. Started by one fixed-point step from the command, it is found as the root of
    h(f) = f_op(f) - f by the secant method kept inside a bracket (Illinois), since the plain
    fixed-point map diverges whenever f_0 dT/df > T_s (the prototype's load grows too fast with f
    for it). Stops when the solved f is within :data:`MOTOR_TOLERANCE` (relative) of the operating
    frequency of its own load. Unchanged ``result`` when the command is reachable, the motor
    stalls at the command, or the solve failed."""
    from ..analysis.limits import motor_check

    if simulate is None:
        from ..api import simulate
    f_cmd = float(result.scalars.get("frequency_Hz", design.drive.frequency))
    if result.status != "ok":
        return result, f_cmd, None
    chk = motor_check(design, result)
    if chk.reaches_command or chk.stalled or not math.isfinite(chk.operating_frequency_Hz):
        return result, f_cmd, None
    # h(f) = f_op(f) - f: h(f_cmd) < 0 (not reachable); h -> T_s > 0 side as f -> 0
    pts = [(f_cmd, chk.operating_frequency_Hz - f_cmd)]
    lo = None  # (f, h) with h > 0
    hi = pts[0]  # (f, h) with h < 0
    f = chk.operating_frequency_Hz
    side = 0
    res = result
    for _k in range(MOTOR_ITERATIONS):
        if not f > 0:
            break
        res = simulate(design, frequency=f, engine=engine)
        if res.status != "ok":
            return res, f_cmd, f"the solve at the motor's operating point {f:.4g} Hz failed ({res.status})"
        chk = motor_check(res.design, res)
        if chk.stalled:
            return res, f_cmd, "stalled"
        h = chk.operating_frequency_Hz - f
        if abs(h) <= MOTOR_TOLERANCE * f:
            return res, f_cmd, None
        if h > 0:
            lo = (f, h)
            if side == +1:
                hi = (hi[0], hi[1] / 2)
            side = +1
        else:
            hi = (f, h)
            if side == -1 and lo is not None:
                lo = (lo[0], lo[1] / 2)
            side = -1
        if lo is None:  # no point below the root yet: the fixed-point step
            f = chk.operating_frequency_Hz
        else:
            f = lo[0] - lo[1] * (hi[0] - lo[0]) / (hi[1] - lo[1])
    chk = motor_check(res.design, res)
    return res, f_cmd, (f"the motor's operating point did not settle in {MOTOR_ITERATIONS} solves: the answer is at "
                        f"{float(res.scalars.get('frequency_Hz', math.nan)):.4g} Hz, whose load's operating point is "
                        f"{chk.operating_frequency_Hz:.4g} Hz")


def _nan_result(design, result, status: str, message: str, warns: tuple) -> SwimResult:
    nan = math.nan
    vals = {k: nan for k in NUMBERS}
    vals["frequency_Hz"] = float(result.scalars.get("frequency_Hz", design.drive.frequency)) if result is not None \
        else design.drive.frequency
    vals["commanded_frequency_Hz"] = vals["frequency_Hz"]
    vals["body_drag_coefficient"] = body_drag(design)[0]
    return SwimResult(design_name=design.name, status=status, message=message, warnings=warns, **vals)


# ======================================================================== swim
def swim(design, result=None, *, frequency=None, transient: bool = False, engine: str | None = None,
         drag_coefficient: float | None = None, motor_limited: bool = True) -> SwimResult:
    """Steady swimming speed, efficiency (eq. 13), energy budget and endurance of ``design``.

    ``result``: a :class:`~magswim.result.SimulationResult` of the tethered flap to reuse (else one
    :func:`magswim.simulate`, at ``frequency`` when given: Hz or "5.2 Hz"). ``transient=True``
    adds the start-up from rest (``transient_time_s``, ``transient_speed_m_per_s``) and the surge
    recoil under the instantaneous thrust (``recoil_*``; about a second more).
    ``drag_coefficient`` overrides body.drag_coefficient (e.g. a calibrated value from
    :func:`fit_body_drag`, which may lie outside the field's plausible range; a warning then says so).
    ``motor_limited`` (default True): when the motor's torque-speed line cannot give the mean load
    at the commanded frequency, the spindle slows; the answer is then solved at the operating point
    (:func:`motor_limited_result`, a few more solves), ``frequency_Hz`` is that frequency,
    ``commanded_frequency_Hz`` the command and a warning gives both; False keeps the imposed speed
    (the paper's model). Warnings are returned in ``SwimResult.warnings`` and also issued as
    :class:`~magswim.errors.MagswimWarning`."""
    from ..design import Design

    if not isinstance(design, Design):
        raise sw.SwimError(f"design: must be a magswim Design; instead received {type(design).__name__}")
    if result is None:
        from ..api import simulate

        result = simulate(design, frequency=frequency, engine=engine)
    else:
        from ..result import SimulationResult

        if not isinstance(result, SimulationResult):
            raise sw.SwimError(f"result: must be a magswim SimulationResult; instead received {type(result).__name__}")
        if frequency is not None:
            from ..units import parse_quantity

            f = parse_quantity(frequency, "Hz", "frequency", example="5.2 Hz")
            if not math.isclose(f, result.design.drive.frequency, rel_tol=1e-12):
                raise sw.SwimError(f"frequency: the result was solved at {result.design.drive.frequency:g} Hz; "
                                   f"instead received {frequency!r} (leave it out, or pass no result)")
        design = result.design
    if drag_coefficient is not None:
        drag_coefficient = sw._finite("drag_coefficient", drag_coefficient, positive=True)
    f_cmd = float(result.scalars.get("frequency_Hz", design.drive.frequency))
    limited = None
    if motor_limited and result.status == "ok":
        from ..api import simulate as _simulate

        solved, f_cmd, why = motor_limited_result(design, result, engine=engine, simulate=_simulate)
        if solved is not result:
            limited = (result, why)
            result, design = solved, solved.design
    out = _swim(design, result, transient, drag_coefficient, commanded=f_cmd, limited=limited)
    for w in out.warnings:
        _warnings.warn(w, MagswimWarning, stacklevel=2)
    return out


def _swim(design, result, transient: bool, drag_override: float | None = None, *, commanded: float | None = None,
          limited=None) -> SwimResult:
    from ..analysis.limits import drag_regime_warning

    warns: list[str] = list(drag_regime_warning(design))  # the thrust and drag laws' own validity first
    # solved at the motor's operating point: the warnings that the outputs are for the imposed
    # (unreachable) speed are replaced by the one below
    motor_warns, stalled = (_motor_check(design, result, without=("slows",) if limited is not None else ())
                            if result.status == "ok" else ((), False))
    f = float(result.scalars.get("frequency_Hz", design.drive.frequency))
    commanded = f if commanded is None else float(commanded)
    if limited is not None:
        first, why = limited
        # the command's max-frequency warning stays
        warns += list(_motor_check(first.design, first, only=("max_frequency",))[0])
        if why == "stalled":
            warns.append(f"the motor cannot hold the commanded {commanded:g} Hz and, with the load solved on the way to "
                         f"its operating point, stalls at {f:.4g} Hz: speed 0")
        else:
            from ..analysis.limits import motor_check

            chk = motor_check(design, result)
            warns.append(f"the motor cannot reach the commanded {commanded:g} Hz under the robot's load: the spindle slows "
                         f"to {f:.4g} Hz, where its torque-speed line meets the mean load ({chk.mean_load_torque_Nm * 1e3:.3g} "
                         f"mN m); every output is at {f:.4g} Hz (swim(..., motor_limited=False) keeps the imposed "
                         f"{commanded:g} Hz)")
            if why:
                warns.append(why)
    warns += motor_warns
    if result.status != "ok":
        warns.append(f"the tethered solve ended with status {result.status!r} ({result.message}): no swimming answer")
        out = _nan_result(design, result, result.status, result.message, tuple(warns))
        return replace(out, commanded_frequency_Hz=commanded, motor_limited=limited is not None)
    n = design.body.n_flaps
    thrust = thrust_of(result)
    cd, assumed = body_drag(design) if drag_override is None else (drag_override, False)
    if assumed:
        warns.append(f"body.drag_coefficient is not set: C_D = {cd:g} assumed (a blunt square prism); calibrate it "
                     "from a measured speed (magswim calibrate body-drag)")
    elif not sw.PLAUSIBLE_BODY_DRAG[0] <= cd <= sw.PLAUSIBLE_BODY_DRAG[1]:
        warns.append(implausible_drag_message(cd))
    drag = drag_of(design, cd, result)
    mass, added = body_mass(design), body_added_mass(design)
    p_abs = float(result.scalars["energy_per_revolution_robot_J"]) * f
    diss = result.scalars.get("flap_dissipation_per_revolution_J", math.nan) - \
        result.scalars.get("contact_dissipation_per_revolution_J", 0.0)
    p_fluid = n * max(float(diss), 0.0) * f
    steady = sw.steady_speed(n, thrust, drag)
    if not steady.found:
        warns.append(steady.message)
    u = 0.0 if stalled else steady.speed
    if stalled:
        warns.append("the motor stalls at this frequency (motor check): speed 0; the powers and the endurance are "
                     "those of the imposed spindle speed")
    elif steady.found and steady.message:
        warns.append(steady.message)
    t_u = float(n * thrust(u)) if math.isfinite(u) else math.nan
    d_body = float(drag.body(u)) if math.isfinite(u) else math.nan
    d_fric = float(drag.friction(u)) if math.isfinite(u) else math.nan
    d_flap = float(drag.flapping_part(u)) if math.isfinite(u) else math.nan
    d_flaps = d_fric + d_flap
    u_pow = sw.power_limited_speed(n, thrust, p_fluid)
    adv = u / thrust.tip_speed_rms if thrust.tip_speed_rms > 0 and math.isfinite(u) else math.nan
    if math.isfinite(u) and u > u_pow:
        warns.append(f"the predicted speed {u * 1e3:.4g} mm/s exceeds the power-limited speed {u_pow * 1e3:.4g} mm/s: at it the "
                     f"flaps' rate of working in Lighthill's theory exceeds the {p_fluid * 1e3:.3g} mW they dissipate in the water "
                     "(the tethered thrust over-predicts swimming; docs/robot.md)")
    if math.isfinite(adv) and adv > 0.3:
        warns.append(f"the speed is {adv:.2g} x the rms tip velocity: the tethered flap kinematics used for the thrust no "
                     "longer hold at such a speed")
    if abs(thrust.thrust_samples_ratio - 1) > 0.02:
        warns.append(f"the window's samples give a thrust {thrust.thrust_samples_ratio:.4g} x the exact running integral: "
                     "raise solver.samples_per_period for the speed-dependent terms")
    budget = en.budget_of(design, p_abs, motor_running=True)
    consistent = True
    if math.isfinite(u):
        eta = en.mechanism_efficiency(t_u, u, p_abs) if p_abs > 0 or t_u * u == 0 else math.nan
        useful = (d_body + d_flaps) * u
        if t_u * u > p_abs:
            consistent = False
            warns.append(f"NOT ENERGETICALLY CONSISTENT: the useful power T(U) U = {t_u * u * 1e3:.4g} mW exceeds the "
                         f"{p_abs * 1e3:.4g} mW absorbed at the spindle (eq. 13 gives {eta * 100:.4g} %, above 100 %): the "
                         f"speed {u * 1e3:.4g} mm/s is above what the absorbed power can drive; the tethered thrust "
                         "over-predicts swimming (docs/robot.md, 'The gap')")
    else:
        eta = useful = math.nan
    tr = None
    t90 = rc_mean = rc_amp = math.nan
    if math.isfinite(u) and u > 0:
        tr = sw.surge_transient(n, thrust, drag, mass, added, u_steady=u)
        t90 = tr.time_to_90_percent
        flap_period = 1.0 / (design.rotor.n_magnets * f)
        if math.isfinite(t90) and t90 < 3 * flap_period:
            warns.append(f"the start-up to 90 % of the speed takes {t90 * 1e3:.3g} ms, shorter than a few flap periods "
                         f"(3 x {flap_period * 1e3:.3g} ms): a surge equation driven by the cycle-mean thrust does not "
                         "describe it; the recoil model (transient=True, the instantaneous thrust) is the better "
                         "description")
        if transient:
            t_w, z_w, zd_w = _window(result)
            v_w, s_w = tip_kinematics(design, t_w, z_w, zd_w)
            delays = [j / (n * f) for j in range(n)]
            rc = sw.surge_recoil(n, t_w, v_w, s_w, virtual_mass=thrust.virtual_mass, sign=thrust.sign, drag=drag,
                                 mass=mass, added_mass=added, u0=u, delays=delays)
            rc_mean, rc_amp = rc.mean_speed, rc.speed_amplitude
    peak = float(result.scalars.get("peak_torque_robot_Nm", math.nan)) * 2 * math.pi * f
    eta_peak = t_u * u / peak if math.isfinite(u) and peak > 0 else math.nan
    return SwimResult(
        design_name=design.name, status="ok", message=result.message, frequency_Hz=f, commanded_frequency_Hz=commanded,
        speed_m_per_s=u, speed_body_lengths_per_s=u / design.body.length,
        thrust_tethered_N=n * thrust.t0, thrust_at_speed_N=t_u, drag_at_speed_N=d_body + d_flaps,
        drag_body_N=d_body, drag_flaps_N=d_flaps, drag_flap_friction_N=d_fric, drag_flapping_N=d_flap,
        flapping_drag_coefficient_N_s_per_m=drag.flapping.linear_coefficient if drag.flapping else 0.0,
        body_drag_coefficient=cd,
        thrust_speed_coefficient_N_s2_per_m2=n * thrust.b2, thrust_cross_coefficient_N_s_per_m=n * thrust.b1,
        mass_kg=mass, added_mass_kg=added, time_to_90_percent_s=t90, tip_speed_rms_m_per_s=thrust.tip_speed_rms,
        advance_ratio=adv, speed_power_limit_m_per_s=u_pow, efficiency=eta, efficiency_peak_torque=eta_peak,
        efficiency_overall=useful / budget.power_electrical_W if budget.power_electrical_W > 0 else math.nan,
        power_absorbed_W=p_abs, power_useful_W=useful, power_motor_electrical_W=budget.power_motor_W,
        power_electronics_W=budget.power_electronics_W, power_electrical_W=budget.power_electrical_W,
        battery_current_A=budget.battery_current_A, battery_energy_J=budget.battery_energy_J,
        endurance_s=budget.endurance_s, recoil_mean_speed_m_per_s=rc_mean, recoil_speed_amplitude_m_per_s=rc_amp,
        warnings=tuple(dict.fromkeys(warns)), stalled=stalled,
        body_drag_assumed=assumed, energetically_consistent=consistent, motor_limited=limited is not None,
        transient_time_s=tr.time if (transient and tr is not None) else None,
        transient_speed_m_per_s=tr.speed if (transient and tr is not None) else None,
    )


def implausible_drag_message(cd: float) -> str:
    lo, hi = sw.PLAUSIBLE_BODY_DRAG
    return (f"body.drag_coefficient = {cd:.4g} is outside {lo:g}-{hi:g}, the range of real bodies of this shape "
            "(streamlined ~0.1, blunt box ~1, plate across the stream ~2)")


# ======================================================================== calibration
@dataclass(frozen=True)
class BodyDragFit:
    """C_D from one measured speed with the speed-dependent thrust (SI)."""

    drag_coefficient: float
    speed: float  # m/s, measured
    frequency: float  # Hz
    thrust_tethered: float  # N, robot, U = 0
    thrust_at_speed: float  # N, robot, at the measured speed
    drag_flaps: float  # N, flaps' own drag at the measured speed (friction + flapping)
    area: float  # m^2
    fluid_density: float
    warnings: tuple[str, ...] = ()


def fit_body_drag(design, frequency, speed, *, result=None, engine: str | None = None) -> BodyDragFit:
    """Body drag coefficient C_D such that the steady speed at ``frequency`` is ``speed``: n T(U) =
    1/2 rho_f C_D A U^2 + D_flaps(U) with T(U) the speed-dependent thrust. Warns
    (:class:`~magswim.errors.MagswimWarning`) when C_D is outside what bodies of this shape have."""
    from ..units import parse_quantity

    f = parse_quantity(frequency, "Hz", "frequency", example="5.2 Hz")
    u = parse_quantity(speed, "m/s", "speed", example="37 mm/s")
    if not f > 0:
        raise sw.SwimError(f"frequency: must be > 0 Hz; instead received {frequency!r}")
    if not u > 0:
        raise sw.SwimError(f"speed: must be > 0 m/s; instead received {speed!r}")
    if result is None:
        from ..api import simulate

        result = simulate(design, frequency=f, engine=engine)
    if result.status != "ok":
        raise sw.SwimError(f"the model solve at f = {f:g} Hz failed ({result.status}: {result.message})")
    design = result.design
    n = design.body.n_flaps
    thrust = thrust_of(result)
    drag = drag_of(design, 1.0, result)
    cd = sw.drag_coefficient_from_speed(u, n, thrust, drag)
    warns = ()
    lo, hi = sw.PLAUSIBLE_BODY_DRAG
    if not lo <= cd <= hi:
        warns = (calibration_warning(cd, u, f, n * thrust(u), drag.flaps(u), design),)
        _warnings.warn(warns[0], MagswimWarning, stacklevel=2)
    return BodyDragFit(drag_coefficient=float(cd), speed=u, frequency=f, thrust_tethered=n * thrust.t0,
                       thrust_at_speed=float(n * thrust(u)), drag_flaps=float(drag.flaps(u)), area=drag.area,
                       fluid_density=design.fluid.density, warnings=warns)


def calibration_warning(cd, u, f, thrust_u, drag_flaps, design) -> str:
    lo, hi = sw.PLAUSIBLE_BODY_DRAG
    a = design.body.width**2
    q = 0.5 * design.fluid.density * a * u * u
    return (f"calibrated body.drag_coefficient = {cd:.4g} is outside {lo:g}-{hi:g}, what bodies of this shape have: "
            f"the model's thrust at {u * 1e3:.4g} mm/s and {f:g} Hz is {thrust_u * 1e3:.4g} mN, while a C_D of 1 gives "
            f"{(q + drag_flaps) * 1e3:.3g} mN of drag (body {q * 1e3:.3g} mN + flaps' friction and flapping {drag_flaps * 1e3:.3g} mN); "
            "the tethered thrust does not carry over to free swimming (docs/robot.md, 'The gap')")


# ======================================================================== many designs
def swim_many(designs: Sequence | Iterable, *, progress: Callable[[int], None] | None = None,
              frequency=None):
    """:func:`swim` for each design (one tethered solve each), as an ``xarray.Dataset`` over
    ``design``: one variable per number of :data:`NUMBERS` (units in its attributes), ``status``,
    ``warnings`` (the lines joined by :data:`magswim.batch.WARNING_SEPARATOR`), ``stalled``,
    ``energetically_consistent`` and the design names as a coordinate.
    ``progress`` is called with the number of designs done."""
    import xarray as xr

    designs = list(designs)
    rows: list[SwimResult] = []
    for i, d in enumerate(designs):
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore", MagswimWarning)
            try:
                rows.append(swim(d, frequency=frequency))
            except sw.SwimError as exc:
                rows.append(_nan_result(d, None, "failed", str(exc), (str(exc),)))
        if progress:
            progress(i + 1)
    data = {k: ("design", np.array([getattr(r, k) for r in rows], float), {"units": u, "long_name": desc})
            for k, (u, desc) in NUMBERS.items()}
    data["status"] = ("design", np.array([r.status for r in rows], dtype=object))
    from ..batch import WARNING_SEPARATOR

    data["warnings"] = ("design", np.array([WARNING_SEPARATOR.join(r.warnings) for r in rows], dtype=object))
    data["stalled"] = ("design", np.array([r.stalled for r in rows], bool))
    data["energetically_consistent"] = ("design", np.array([r.energetically_consistent for r in rows], bool))
    coords = {"design": np.arange(len(rows)), "design_name": ("design", np.array([r.design_name for r in rows], dtype=object))}
    return xr.Dataset(data, coords=coords, attrs={"title": "magswim swim_many: robot swimming speed and energy budget"})
