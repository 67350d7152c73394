"""A port of svquad's flight controller (``src/control/``) to Python.

Line for line the same laws, limits and order of operations as ``Controller::update``
(``src/control/mod.rs``), the PID (``pid.rs``), the mixer (``mixer.rs``) and the plate
targets (``plates.rs``), so that MuJoCo's plant can be flown by the same controller that
flies svquad's. :mod:`validation.fidelity` proves the port: fed svquad's own trace states it
reproduces svquad's commanded thrusts over whole scenarios.

Setpoints are plain tuples tagged by a kind string, mirroring the Rust enums:

* horizontal: ``("position", (n, e), (vn_ff, ve_ff))``, ``("velocity", (vn, ve), (an_ff, ae_ff))``,
  ``("acceleration", (an, ae))``, ``("attitude", roll, pitch)``, ``("rates", (p, q))``;
* vertical: ``("altitude", alt, climb_ff)``, ``("climb_rate", rate)``, ``("acceleration", up)``,
  ``("collective", n)``;
* heading: ``("angle", yaw)``, ``("rate", yaw_rate)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


def clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else min(x, hi)


def wrap_pi(a: float) -> float:
    """Wraps an angle to (−π, π] (``control::wrap_pi``; Python's float % is Rust's rem_euclid
    for a positive modulus)."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    return w + 2.0 * math.pi if w <= -math.pi else w


@dataclass
class Gains:
    p: float
    i: float
    d: float


class Pid:
    """``control::Pid``: derivative on a caller-supplied rate error, bounded integral."""

    def __init__(self, gains: Gains, integral_limit: float):
        self.gains = gains
        self.integral_limit = integral_limit
        self.integral = 0.0

    def update(self, error: float, rate_error: float, dt: float) -> float:
        self.integrate(error, dt)
        return self.gains.p * error + self.integral_term() + self.gains.d * rate_error

    def integrate(self, error: float, dt: float) -> None:
        if self.gains.i == 0.0:
            self.integral = 0.0
            return
        bound = self.integral_limit / self.gains.i
        self.integral = clamp(self.integral + error * dt, -bound, bound)

    def integral_term(self) -> float:
        return self.gains.i * self.integral

    def reset(self) -> None:
        self.integral = 0.0


def mix(u1: float, u2: float, u3: float, u4: float, lo: float, hi: float) -> list[float]:
    """The '+' FRD mixer: T1 = U1+U3−U4, T2 = U1−U2+U4, T3 = U1−U3−U4, T4 = U1+U2+U4."""
    return [clamp(t, lo, hi) for t in (u1 + u3 - u4, u1 - u2 + u4, u1 - u3 - u4, u1 + u2 + u4)]


@dataclass
class ControllerConfig:
    """``control::ControllerConfig::from_params``."""

    alt: Gains
    roll: Gains
    pitch: Gains
    yaw: Gains
    xy: Gains
    plate: Gains
    att_limit: float
    integral_limit: float
    assist_travel: float
    plate_travel: float
    profile: str  # "speed-limited" or "paper"
    xy_vel_max: float
    z_vel_max_up: float
    z_vel_max_dn: float
    mass: float
    gravity: float
    thrust_min: float
    thrust_max: float

    @classmethod
    def from_params(cls, p: dict[str, float]) -> ControllerConfig:
        def g(a: str, b: str, c: str) -> Gains:
            return Gains(p[a], p[b], p[c])

        return cls(
            alt=g("SV_ALT_P", "SV_ALT_I", "SV_ALT_D"),
            roll=g("SV_ROLL_P", "SV_ROLL_I", "SV_ROLL_D"),
            pitch=g("SV_PITCH_P", "SV_PITCH_I", "SV_PITCH_D"),
            yaw=g("SV_YAW_P", "SV_YAW_I", "SV_YAW_D"),
            xy=g("SV_XY_P", "SV_XY_I", "SV_XY_D"),
            plate=g("SV_EP_P", "SV_EP_I", "SV_EP_D"),
            att_limit=p["SV_ATT_LIM"],
            integral_limit=p["SV_INT_LIM"],
            assist_travel=p["SV_ASSIST_R"],
            plate_travel=p["SV_PLATE_TRAVEL"],
            profile="paper" if int(p["SV_POS_PROFILE"]) == 1 else "speed-limited",
            xy_vel_max=p["MPC_XY_VEL_MAX"],
            z_vel_max_up=p["MPC_Z_VEL_MAX_UP"],
            z_vel_max_dn=p["MPC_Z_VEL_MAX_DN"],
            mass=p["SV_MASS_SHELL"] + p["SV_MASS_EP1"] + p["SV_MASS_EP2"],
            gravity=p["SV_GRAVITY"],
            thrust_min=p["SV_THR_MIN"],
            thrust_max=p["SV_THR_MAX"],
        )


@dataclass
class Setpoint:
    horizontal: tuple
    vertical: tuple
    heading: tuple
    speed_limit: float | None = None
    climb_limit: float | None = None

    @classmethod
    def hold(cls, pos_ned, yaw: float) -> Setpoint:
        return cls(
            horizontal=("position", (pos_ned[0], pos_ned[1]), (0.0, 0.0)),
            vertical=("altitude", -pos_ned[2], 0.0),
            heading=("angle", yaw),
        )


@dataclass
class PlateSetpoint:
    mode: str = "manual"  # "manual", "assist" or "locked"
    pos: list = field(default_factory=lambda: [0.0, 0.0])


@dataclass
class Measured:
    """What the controller reads: NED position and velocity, ZYX Euler angles, FRD rates,
    plate positions and velocities."""

    pos_ned: tuple
    vel_ned: tuple
    euler: tuple
    omega_frd: tuple
    plate_pos: tuple
    plate_vel: tuple


@dataclass
class ControlOutput:
    thrust_cmd: list
    plate_force: list
    attitude_sp: list
    plate_sp: list
    collective: float


def limit_norm(v: tuple, vmax: float) -> tuple:
    n = math.hypot(v[0], v[1])
    if n > vmax and n > 0.0:
        s = vmax / n
        return (v[0] * s, v[1] * s)
    return v


def plate_targets(
    sp: PlateSetpoint, roll: float, pitch: float, cfg: ControllerConfig
) -> list[float]:
    travel = cfg.plate_travel
    if sp.mode == "manual":
        return [clamp(r, -travel, travel) for r in sp.pos]
    if sp.mode == "locked":
        return [0.0, 0.0]
    ra = min(cfg.assist_travel, travel)
    lim = cfg.att_limit
    return [clamp(ra * roll / lim, -ra, ra), clamp(-ra * pitch / lim, -ra, ra)]


class Controller:
    """``control::Controller``: the cascade and its integrators."""

    def __init__(self, cfg: ControllerConfig):
        lim = cfg.integral_limit
        self.cfg = cfg
        self.alt = Pid(cfg.alt, lim)
        self.roll = Pid(cfg.roll, lim)
        self.pitch = Pid(cfg.pitch, lim)
        self.yaw = Pid(cfg.yaw, lim)
        self.north = Pid(cfg.xy, lim)
        self.east = Pid(cfg.xy, lim)
        self.plates = [Pid(cfg.plate, lim), Pid(cfg.plate, lim)]
        self.rate_target: list | None = None

    def clone(self) -> Controller:
        c = Controller(self.cfg)
        for a, b in zip(
            (c.alt, c.roll, c.pitch, c.yaw, c.north, c.east, *c.plates),
            (self.alt, self.roll, self.pitch, self.yaw, self.north, self.east, *self.plates),
        ):
            a.integral = b.integral
        c.rate_target = None if self.rate_target is None else list(self.rate_target)
        return c

    def reset(self) -> None:
        """Forgets the flight-loop integrals and the rate target (not the plates')."""
        for pid in (self.alt, self.roll, self.pitch, self.yaw, self.north, self.east):
            pid.reset()
        self.rate_target = None

    def update(
        self, sp: Setpoint, plate_sp: PlateSetpoint, m: Measured, dt: float
    ) -> ControlOutput:
        roll, pitch, yaw = m.euler
        lim = self.cfg.att_limit

        rate_sp = [0.0, 0.0, 0.0]
        kind = sp.horizontal[0]
        if kind == "rates":
            rates = sp.horizontal[1]
            if self.rate_target is None:
                self.rate_target = [roll, pitch, yaw]
            t = self.rate_target
            t[0] = clamp(t[0] + rates[0] * dt, -lim, lim)
            t[1] = clamp(t[1] + rates[1] * dt, -lim, lim)
            rate_sp[0], rate_sp[1] = rates[0], rates[1]
            roll_sp, pitch_sp = t[0], t[1]
        elif kind == "attitude":
            self.rate_target = None
            roll_sp, pitch_sp = (
                clamp(sp.horizontal[1], -lim, lim),
                clamp(sp.horizontal[2], -lim, lim),
            )
        else:
            self.rate_target = None
            accel = self._horizontal_accel(sp.horizontal, sp.speed_limit, m, dt)
            roll_sp, pitch_sp = self._tilt_for(accel, yaw)

        if sp.heading[0] == "angle":
            yaw_sp = sp.heading[1]
        else:
            r = sp.heading[1]
            rate_sp[2] = r
            if self.rate_target is None:
                self.rate_target = [roll, pitch, yaw]
            self.rate_target[2] = wrap_pi(self.rate_target[2] + r * dt)
            yaw_sp = self.rate_target[2]

        collective = self._collective(sp, m, roll, pitch, dt)

        w = m.omega_frd
        u2 = self.roll.update(roll_sp - roll, rate_sp[0] - w[0], dt)
        u3 = self.pitch.update(pitch_sp - pitch, rate_sp[1] - w[1], dt)
        u4 = self.yaw.update(wrap_pi(yaw_sp - yaw), rate_sp[2] - w[2], dt)
        thrust = mix(collective, u2, u3, u4, self.cfg.thrust_min, self.cfg.thrust_max)

        plate_sp_m = plate_targets(plate_sp, roll, pitch, self.cfg)
        force = [
            self.plates[k].update(plate_sp_m[k] - m.plate_pos[k], -m.plate_vel[k], dt)
            for k in range(2)
        ]
        return ControlOutput(thrust, force, [roll_sp, pitch_sp, yaw_sp], plate_sp_m, collective)

    def _horizontal_accel(self, h: tuple, speed_limit, m: Measured, dt: float) -> tuple:
        vel = (m.vel_ned[0], m.vel_ned[1])
        g = self.cfg.xy
        kind = h[0]
        if kind == "position":
            ne, vff = h[1], h[2]
            err = (ne[0] - m.pos_ned[0], ne[1] - m.pos_ned[1])
            v_max = min(
                self.cfg.xy_vel_max if speed_limit is None else speed_limit, self.cfg.xy_vel_max
            )
            if self.cfg.profile == "paper":
                return (
                    self.north.update(err[0], vff[0] - vel[0], dt),
                    self.east.update(err[1], vff[1] - vel[1], dt),
                )
            if g.d > 0.0:
                ratio = g.p / g.d
                wanted = (err[0] * ratio + vff[0], err[1] * ratio + vff[1])
            else:
                wanted = vff
            v_d = limit_norm(wanted, v_max)
            if math.hypot(wanted[0], wanted[1]) <= v_max:
                self.north.integrate(err[0], dt)
                self.east.integrate(err[1], dt)
            kd = g.d if g.d > 0.0 else g.p
            return (
                kd * (v_d[0] - vel[0]) + self.north.integral_term(),
                kd * (v_d[1] - vel[1]) + self.east.integral_term(),
            )
        if kind == "velocity":
            v_d = limit_norm(h[1], self.cfg.xy_vel_max)
            kd = g.d if g.d > 0.0 else g.p
            return ((v_d[0] - vel[0]) * kd + h[2][0], (v_d[1] - vel[1]) * kd + h[2][1])
        if kind == "acceleration":
            return h[1]
        return (0.0, 0.0)

    def _tilt_for(self, accel: tuple, yaw: float) -> tuple:
        s, c = math.sin(yaw), math.cos(yaw)
        g = self.cfg.gravity
        lim = self.cfg.att_limit
        pitch = -(accel[0] * c + accel[1] * s) / g
        roll = (-accel[0] * s + accel[1] * c) / g
        return clamp(roll, -lim, lim), clamp(pitch, -lim, lim)

    def _collective(self, sp: Setpoint, m: Measured, roll: float, pitch: float, dt: float) -> float:
        cfg = self.cfg
        hover = cfg.mass * cfg.gravity / 4.0
        tilt = max(math.cos(roll) * math.cos(pitch), 0.5)
        feed = hover / tilt
        alt = -m.pos_ned[2]
        climb = -m.vel_ned[2]
        g = cfg.alt
        up = cfg.z_vel_max_up if sp.climb_limit is None else min(sp.climb_limit, cfg.z_vel_max_up)
        down = cfg.z_vel_max_dn
        kind = sp.vertical[0]
        if kind == "collective":
            return sp.vertical[1]
        if kind == "acceleration":
            return feed * (1.0 + sp.vertical[1] / cfg.gravity)
        if kind == "altitude":
            alt_m, climb_ff = sp.vertical[1], sp.vertical[2]
            err = alt_m - alt
            if cfg.profile == "paper":
                return feed + self.alt.update(err, climb_ff - climb, dt)
            wanted = err * g.p / g.d + climb_ff if g.d > 0.0 else climb_ff
            v_d = clamp(wanted, -down, up)
            if v_d == wanted:
                self.alt.integrate(err, dt)
            kd = g.d if g.d > 0.0 else g.p
            return feed + kd * (v_d - climb) + self.alt.integral_term()
        # climb rate
        v_d = clamp(sp.vertical[1], -down, up)
        kd = g.d if g.d > 0.0 else g.p
        return feed + kd * (v_d - climb)
