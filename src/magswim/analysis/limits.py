"""Motor limits of a solved design: can the spindle motor turn the robot as the model assumes?

The paper's model imposes the spindle speed (Sec. III-A8: "a constant angular speed is assumed
for the rotating magnets"). :func:`motor_check` keeps that solution as it is and reports, beside
it, what the motor's torque-speed line (:mod:`magswim.physics.motor`) says about it:

* the robot's load torque on the spindle: the MR torque of every flap, flap j at angle
  2 pi j / n_flaps around the body seeing the rotor at phi - 2 pi j / n_flaps, summed. Its mean,
  the one the motor must supply, is the complete torque's (the net motor work per revolution over
  2 pi, equal to the flaps' dissipation: energy-consistent; eq. (10)'s torque omits the couples on
  the rotor dipoles, and its mean is reported beside it); the mean is n_flaps times one flap's (a
  delay does not change a periodic mean). The peak is that of eq. (10)'s summed torque: n_flaps
  times one flap's only when the flaps are in phase (n_flaps divides N_m, equal rotor signs), and
  lower otherwise (the pipeline's ``peak_torque_robot_Nm``, and ``peak_torque_frozen_robot_Nm``
  with the flaps frozen at rest: the paper's conservative estimate, Fig. 7);
* the torque the line gives at the commanded frequency (full drive);
* the operating point: at full drive the spindle slows under a load until the line's torque
  equals it, so the top speed under the mean load is f_0 (1 - T_mean / T_s); a mean load of at
  least T_s stalls the motor. The load used is the one solved at the commanded frequency (it
  changes with speed; the dynamic spindle with its inertia is a separate model);
* the commanded frequency against ``drive.max_frequency``.

:func:`plausibility_warnings` lists the design's values outside their plausible ranges. Both
feed ``SimulationResult.warnings`` and the sweep's per-point flags. SI throughout.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..physics import motor
from ..physics.parameters import RE_QUADRATIC, quadratic_drag_holds


@dataclass(frozen=True)
class MotorCheck:
    """The motor's limits against one solved design (SI; NaN where the solve gave no value).

    Torques are resisting torques on the spindle, positive when they oppose its rotation."""

    frequency_Hz: float  #: commanded spindle frequency (the model's imposed speed)
    max_frequency_Hz: float  #: drive.max_frequency
    no_load_frequency_Hz: float  #: f_0 of the line (drive.no_load_frequency or its default)
    stall_torque_Nm: float  #: T_s, drive.stall_torque
    n_flaps: int
    in_phase: bool  #: every flap's torque in phase with flap 0's (n_flaps divides N_m, equal signs)
    mean_load_torque_Nm: float  #: mean robot load: net motor work per revolution / 2 pi (complete torque, all flaps)
    mean_load_torque_paper_Nm: float  #: mean of the summed eq. (10) torque of all flaps (no dipole couples)
    absorbed_torque_Nm: float  #: robot's absorbed energy per revolution / 2 pi (eq. 12 on the sum)
    peak_load_torque_Nm: float  #: peak of the summed eq. (10) torque, flaps moving
    peak_load_torque_frozen_Nm: float  #: the same with every flap frozen at rest (Fig. 7)
    available_torque_Nm: float  #: the line's torque at the commanded frequency, full drive
    operating_frequency_Hz: float  #: where the full-drive line meets the mean load (0 when stalled)
    stalled: bool  #: the mean load is at least the stall torque
    reaches_command: bool  #: the line gives the mean load at the commanded frequency
    over_max_frequency: bool  #: commanded frequency above drive.max_frequency
    torque_over_stall: bool  #: peak load (flaps moving) above the stall torque
    frozen_torque_over_stall: bool  #: peak load with the flaps frozen above the stall torque
    warnings: tuple[str, ...] = ()  #: one line each, with the numbers and units
    #: the kind of each warning, in the same order: "max_frequency", "stall", "slows" (the spindle
    #: cannot hold the command: the outputs are for the imposed speed), "peak", "frozen_peak"
    warning_kinds: tuple[str, ...] = ()

    @property
    def operating_point(self) -> tuple[float, float]:
        """(frequency [Hz], torque [N m]) where the full-drive line meets the mean load."""
        return self.operating_frequency_Hz, motor.line_torque(
            motor.angular(self.operating_frequency_Hz), self.stall_torque_Nm,
            motor.angular(self.no_load_frequency_Hz))


def _torque(t: float) -> str:
    mn = 1e3 * t
    return f"{mn:.2f} mN m" if abs(mn) >= 0.01 or mn == 0 else f"{mn:.3g} mN m"


def _hz(f: float) -> str:
    return f"{f:.4g} Hz"


def _get(scalars: Mapping[str, Any], key: str) -> float:
    v = scalars.get(key)
    return float(v) if v is not None else math.nan


#: the scalars :func:`motor_check` reads (a mapping with these is enough; NaN: not known)
MOTOR_INPUTS = ("frequency_Hz", "mean_torque_moving_Nm", "motor_work_per_revolution_per_flap_J",
                "energy_per_revolution_robot_J", "peak_torque_robot_Nm", "peak_torque_frozen_robot_Nm")


def in_phase(design) -> bool:
    """True when every flap's torque is flap 0's (n_flaps divides N_m and the rotor magnets
    have equal signs): then the robot's peak torque is n_flaps times one flap's."""
    signs = design.derived.rotor_signs
    return design.rotor.n_magnets % design.body.n_flaps == 0 and all(s == signs[0] for s in signs)


def motor_check(design, result) -> MotorCheck:
    """The motor's limits against ``result`` (a :class:`~magswim.result.SimulationResult`, or its
    ``scalars`` mapping) solved for ``design``. Reports; changes nothing of the solution."""
    sc = getattr(result, "scalars", result)
    d = design.drive
    n = design.body.n_flaps
    f = _get(sc, "frequency_Hz")
    if math.isnan(f):
        f = d.frequency
    f0 = design.derived.no_load_frequency
    ts = d.stall_torque
    w0 = motor.angular(f0)
    mean_paper = -n * _get(sc, "mean_torque_moving_Nm")
    mean = n * _get(sc, "motor_work_per_revolution_per_flap_J") / (2 * math.pi)
    absorbed = _get(sc, "energy_per_revolution_robot_J") / (2 * math.pi)
    peak = _get(sc, "peak_torque_robot_Nm")
    peak_fr = _get(sc, "peak_torque_frozen_robot_Nm")
    available = motor.line_torque(motor.angular(f), ts, w0)
    if math.isnan(mean):
        w_op, stalled = math.nan, False
    else:
        w_op, stalled = motor.operating_speed(mean, ts, w0)
    f_op = motor.frequency(w_op)
    reaches = bool(not stalled and not math.isnan(mean) and available >= mean)
    over_max = f > d.max_frequency * (1 + 1e-12)
    over = bool(peak > ts)
    over_fr = bool(peak_fr > ts)
    phase = in_phase(design)
    warnings, kinds = [], []

    def say(kind: str, text: str) -> None:
        kinds.append(kind)
        warnings.append(text)

    if over_max:
        say("max_frequency", f"drive.frequency = {_hz(f)} is above the motor's maximum drive.max_frequency = "
                        f"{_hz(d.max_frequency)}: the motor cannot turn the spindle that fast")
    if stalled:
        say("stall", f"mean robot torque {_torque(mean)} ({n} flaps) is at least the stall torque {_torque(ts)}: "
                        f"the motor stalls (its torque-speed line gives less at any speed); the outputs are for a "
                        f"spindle the motor cannot turn")
    elif not math.isnan(mean) and not reaches and f >= f0:
        say("slows", f"at {_hz(f)}, above the no-load speed {_hz(f0)} of the motor's torque-speed line, the motor "
                        f"gives no torque: under the mean robot torque {_torque(mean)} the spindle turns at "
                        f"{_hz(f_op)} at most; the outputs are for the imposed {_hz(f)}")
    elif not math.isnan(mean) and not reaches:
        say("slows", f"at {_hz(f)} the motor gives {_torque(available)} at full drive, less than the mean robot "
                        f"torque {_torque(mean)}: the spindle slows to {_hz(f_op)}, where its torque-speed line "
                        f"(stall {_torque(ts)}, no load {_hz(f0)}) meets that load; the outputs are for the "
                        f"imposed {_hz(f)}")
    arrangement = f"{n} flaps in phase" if phase else f"{n} flaps, out of phase"
    if over:
        frozen = f"; {_torque(peak_fr)} with the flaps frozen at rest" if not math.isnan(peak_fr) else ""
        mean_txt = f" (the motor supplies the mean, {_torque(mean)})" if mean > 0 else ""
        say("peak", f"peak robot torque {_torque(peak)} ({arrangement}{frozen}) exceeds the stall torque "
                        f"{_torque(ts)}: the spindle's inertia must carry it through every magnet passage{mean_txt}")
    elif over_fr:
        say("frozen_peak", f"with the flaps at rest (start-up; the paper's conservative estimate, Fig. 7) the peak robot "
                        f"torque is {_torque(peak_fr)} ({arrangement}), above the stall torque {_torque(ts)}: the "
                        f"motor may not start the spindle from rest (moving, the peak is {_torque(peak)})")
    return MotorCheck(
        frequency_Hz=f, max_frequency_Hz=d.max_frequency, no_load_frequency_Hz=f0, stall_torque_Nm=ts, n_flaps=n,
        in_phase=phase, mean_load_torque_Nm=mean, mean_load_torque_paper_Nm=mean_paper, absorbed_torque_Nm=absorbed,
        peak_load_torque_Nm=peak, peak_load_torque_frozen_Nm=peak_fr, available_torque_Nm=available,
        operating_frequency_Hz=f_op, stalled=bool(stalled), reaches_command=reaches, over_max_frequency=bool(over_max),
        torque_over_stall=over, frozen_torque_over_stall=over_fr, warnings=tuple(warnings),
        warning_kinds=tuple(kinds))


def plausibility_warnings(design, memo: dict | None = None) -> tuple[str, ...]:
    """The warning of every field of ``design`` outside its plausible range (the text the design
    gave when it was built, without the hint about plain numbers, which needs the raw input).
    ``memo``: a dict kept by the caller over designs that share section objects (a batch made by
    ``with_changes``): each section object is then looked up once."""
    from ..design.schema import SECTIONS

    out: tuple[str, ...] = ()
    for key in SECTIONS:
        sec = getattr(design, key)
        if memo is None:
            out += _section_warnings(sec)
            continue
        got = memo.get(id(sec))
        if got is None or got[0] is not sec:
            got = memo[id(sec)] = (sec, _section_warnings(sec))  # the section is kept: its id stays its own
        out += got[1]
    return out


@functools.lru_cache(maxsize=4096)
def _section_warnings(section) -> tuple[str, ...]:
    """The plausibility warnings of one (frozen, hashable) design section: the designs of a sweep
    share most of their sections, so each is checked once."""
    from ..design.fields import plausibility_warning

    out = []
    for f in dataclasses.fields(section):
        msg = plausibility_warning(f"{section._name}.{f.name}", getattr(section, f.name), None, f.metadata["spec"])
        if msg:  # the value, not its raw text: no plain-number hint
            out.append(msg)
    return tuple(out)


def drag_regime_warning(design) -> tuple[str, ...]:
    """A note when the paper's Reynolds estimate (Sec. III-A4) is below :data:`RE_QUADRATIC`:
    eq. (7)'s quadratic drag is then outside its regime (the criterion ``magswim scaling``
    marks with ``drag_law_valid``); empty otherwise."""
    re_ = design.derived.reynolds
    if quadratic_drag_holds(re_) or re_ != re_:
        return ()
    return (f"fluid: the Reynolds estimate Re = {re_:.3g} (flap.width x fluid.reference_stroke / "
            f"(fluid.kinematic_viscosity x tau_m/2), Sec. III-A4) is below {RE_QUADRATIC:g}: eq. (7)'s quadratic "
            "drag leaves its regime (viscous drag takes over; the paper argues for eq. (7) from Re ~ 2e3), so the "
            "fluid force, the thrust and the swimming speed are extrapolated",)


def design_warnings(design, memo: dict | None = None) -> tuple[str, ...]:
    """The design's plausibility warnings, a note where eq. (7)'s drag law leaves its regime
    (:func:`drag_regime_warning`), and a note for each option this (single-flap, imposed speed)
    solve does not use (``memo``: see :func:`plausibility_warnings`)."""
    out = plausibility_warnings(design, memo) + drag_regime_warning(design)
    if getattr(design.drive, "spindle", "imposed") == "motor":
        out += ("drive.spindle = 'motor' is used only by the robot model (magswim robot, magswim.simulate_robot); "
                "this solve imposes the spindle speed, as the paper's model does",)
    return out


def warnings_of(design, result) -> tuple[str, ...]:
    """Every warning of a solved design: the design's (:func:`design_warnings`), then the motor's."""
    return design_warnings(design) + motor_check(design, result).warnings


#: the per-point flags a batch or sweep records: name -> (MotorCheck attribute, meaning)
FLAGS = {
    "motor_stalled": ("stalled", "1: the mean robot torque is at least drive.stall_torque (the motor stalls)"),
    "over_max_frequency": ("over_max_frequency", "1: drive.frequency is above drive.max_frequency"),
    "torque_over_stall": ("torque_over_stall", "1: the peak robot torque (flaps moving) exceeds drive.stall_torque"),
}

#: the value of a flag that could not be computed (an invalid point, or a solve without the torques)
UNKNOWN = -1


def flags(check: MotorCheck) -> dict[str, int]:
    """The per-point flags (0/1; :data:`UNKNOWN` where the solve gave no torque)."""
    out = {k: int(getattr(check, attr)) for k, (attr, _m) in FLAGS.items()}
    if math.isnan(check.mean_load_torque_Nm):
        out["motor_stalled"] = UNKNOWN
    if math.isnan(check.peak_load_torque_Nm):
        out["torque_over_stall"] = UNKNOWN
    return out


__all__ = ["FLAGS", "MOTOR_INPUTS", "MotorCheck", "UNKNOWN", "design_warnings", "drag_regime_warning", "flags", "in_phase", "motor_check", "plausibility_warnings",
           "warnings_of"]
