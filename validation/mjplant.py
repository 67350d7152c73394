"""The structure-varying quadrotor built in MuJoCo, from svquad's parameters.

The model (generated as MJCF by :func:`build_mjcf`):

* ``shell``: a body on a free joint, mass SV_MASS_SHELL, diagonal inertia SV_IS_* about its
  centre, which is the body frame's origin (so MuJoCo's free-joint position is svquad's
  shell-centre position);
* ``ep1`` and ``ep2``: child bodies of the shell on slide joints through the shell centre,
  EP1 along body y (FRD +y, i.e. FLU −y), EP2 along body x, with their masses and diagonal
  inertias about their own centres; joint range ±SV_PLATE_TRAVEL enforced by a stiff joint
  limit (see ``STOP_*`` below); no damping, armature or friction;
* four ``motor`` actuators on sites at the motor positions, with gear (0, 0, 1, 0, 0, ±d/b):
  a control of T newtons gives T along body FLU +z (FRD −z) at the motor and the propeller's
  yaw reaction (d/b)·T about body z, CW motors 1 and 3 turning the body CCW seen from above;
* two ``motor`` actuators on the slide joints: a control of U newtons pushes the plate along
  its travel and the shell equally the other way (a joint actuator is an internal force);
* with SIM_DRAG_LIN = k > 0, three ``velocity`` actuators on the free joint's translations
  (gear along world E, N and U), gain k·m and control the wind w in ENU: each gives
  k·m·(w − v) along its axis at the shell centre, with v the shell centre's velocity, which
  is svquad's linear drag on the air-relative velocity. The wind is the constant SIM_WIND_*,
  or, with gusts (SIM_GUST_STD > 0), the wind of each step as svquad's trace recorded it:
  the gusts are a seeded input, and what is checked is the vehicle's response to them;
* gravity SV_GRAVITY along world −z (ENU), contacts off (no floor, no geoms), RK4 at the
  svquad step (1/SIM_RATE_HZ).

Site and joint actuators are re-evaluated at each RK4 stage in the body frame, so the
thrusts turn with the body inside a step exactly as svquad's body-frame thrusts do; the
controls themselves are held over the step, as svquad holds its inputs.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .frames import euler_zyx, rot_from_euler
from .params import Airframe, check_modelled

# The plate stop: a joint limit with MuJoCo's stiffest allowed time constant (2 steps) and
# critical damping, and an impedance close to 1, so the plate barely enters the stop and its
# velocity into the stop is removed within a few steps. svquad instead projects the plate
# onto the stop and applies a momentum-conserving inelastic impact; the two agree to the
# depth the plate enters the stop (see the README's Validation section).
STOP_SOLREF_STEPS = 2.0
STOP_SOLIMP = (0.99, 0.9999, 0.001, 0.5, 2.0)


def _f(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


FLIPS = ("yaw_reaction", "ep1_axis", "thrust_arm_y")


def build_mjcf(p: dict[str, float], flip: tuple[str, ...] = ()) -> str:
    """MJCF text of the vehicle described by the parameters ``p`` (see the module doc).

    ``flip`` builds a deliberately wrong model for the negative controls of the tests (each
    a frame-conversion slip that the validation must catch): ``yaw_reaction`` reverses the
    propellers' reaction torques, ``ep1_axis`` slides EP1 along FLU +y (forgetting that FRD
    +y is FLU −y), ``thrust_arm_y`` mirrors the motors' y positions the same way."""
    unknown = set(flip) - set(FLIPS)
    if unknown:
        raise ValueError(f"unknown flips {sorted(unknown)}")
    check_modelled(p)
    af = Airframe(p)
    dt = 1.0 / af.rate_hz
    k = af.yaw_per_thrust
    sites, motors = [], []
    for i, (pos, spin) in enumerate(zip(af.motor_pos_frd, af.motor_spin), 1):
        pos_flu = (pos[0], -pos[1], -pos[2])
        if "thrust_arm_y" in flip:
            pos_flu = (pos_flu[0], -pos_flu[1], pos_flu[2])
        if "yaw_reaction" in flip:
            spin = -spin
        sites.append(f'      <site name="motor{i}" pos="{_vec(pos_flu)}"/>')
        # FRD reaction torque −spin·k·T about z(down) = +spin·k·T about z(up).
        motors.append(
            f'    <motor name="thrust{i}" site="motor{i}" gear="0 0 1 0 0 {_f(spin * k)}"/>'
        )
    travel = af.travel
    solref = f"{_f(STOP_SOLREF_STEPS * dt)} 1"
    solimp = _vec(STOP_SOLIMP)
    plates = []
    for name, axis_flu, mass, inertia in (
        ("ep1", (0.0, 1.0 if "ep1_axis" in flip else -1.0, 0.0), af.m_plate[0], af.i_plate[0]),
        ("ep2", (1.0, 0.0, 0.0), af.m_plate[1], af.i_plate[1]),
    ):
        plates.append(
            f"""      <body name="{name}" pos="0 0 0">
        <joint name="{name}" type="slide" axis="{_vec(axis_flu)}" limited="true"
               range="{_f(-travel)} {_f(travel)}" solreflimit="{solref}" solimplimit="{solimp}"
               damping="0" armature="0" frictionloss="0"/>
        <inertial pos="0 0 0" mass="{_f(mass)}" diaginertia="{_vec(inertia)}"/>
      </body>"""
        )
    drag = []
    if af.drag_lin > 0.0:
        # After the thrusts and the plate forces, as controls 6, 7 and 8.
        kv = af.drag_lin * af.mass
        for axis, gear in (("e", "1 0 0"), ("n", "0 1 0"), ("u", "0 0 1")):
            drag.append(
                f'    <velocity name="drag_{axis}" joint="root" gear="{gear} 0 0 0" kv="{_f(kv)}"/>'
            )
    sites_s, plates_s, motors_s = "\n".join(sites), "\n".join(plates), "\n".join(motors)
    drag_s = "\n".join(drag)
    return f"""<mujoco model="svquad">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(dt)}" integrator="RK4" gravity="0 0 {_f(-af.g)}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="shell" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{_f(af.m_shell)}" diaginertia="{_vec(af.i_shell)}"/>
{sites_s}
{plates_s}
    </body>
  </worldbody>
  <actuator>
{motors_s}
    <motor name="ep1_force" joint="ep1" gear="1"/>
    <motor name="ep2_force" joint="ep2" gear="1"/>
{drag_s}
  </actuator>
</mujoco>
"""


class MujocoPlant:
    """MuJoCo's vehicle behind the same small interface as the svquad plant the runner drives:
    ``place``, ``set_plates``, ``measured_tuple``, ``step``. All inputs and outputs are in
    svquad's frames (NED world, FRD body); the conversion to MuJoCo's ENU/FLU happens here."""

    def __init__(
        self,
        p: dict[str, float],
        measure: str = "shell",
        flip: tuple[str, ...] = (),
        winds: np.ndarray | None = None,
    ):
        """``winds``: the wind of each step, NED, one row per step (svquad's trace at the
        step rate, its ``wind_*_mps`` columns from the second row on); required with gusts,
        which the model has no generator of its own for."""
        if measure not in ("shell", "com"):
            raise ValueError(measure)
        if p.get("SIM_GUST_STD", 0.0) != 0.0 and winds is None:
            raise ValueError(
                "SIM_GUST_STD: the MuJoCo model has no gusts of its own; give it the wind "
                "svquad's trace recorded (winds=...)"
            )
        self.winds = None if winds is None else np.asarray(winds, dtype=float)
        # What the controller is shown as "position" and "velocity": the shell centre (as
        # svquad's multibody model reports it) or, for the attribution experiments of
        # the README's Validation section, the whole vehicle's COM (what the paper model's position is).
        self.measure = measure
        self.params = p
        self.af = Airframe(p)
        self.xml = build_mjcf(p, flip)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.shell = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "shell")
        j1 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ep1")
        j2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ep2")
        self.qadr = (int(m.jnt_qposadr[j1]), int(m.jnt_qposadr[j2]))
        self.vadr = (int(m.jnt_dofadr[j1]), int(m.jnt_dofadr[j2]))
        self.thrust = [0.0] * 4
        self.plate_force = [0.0, 0.0]
        self.steps = 0
        self.dt = m.opt.timestep
        self._r = np.zeros(9)

    # -- set-up -------------------------------------------------------------------------
    def place(self, pos_ned, yaw: float) -> None:
        """At rest at ``pos_ned`` (must be airborne: there is no ground), heading ``yaw``,
        plates retracted, motors at hover thrust."""
        if pos_ned[2] >= 0.0:
            raise ValueError("the MuJoCo model has no ground: start the scenario airborne")
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[0:3] = (pos_ned[1], pos_ned[0], -pos_ned[2])
        r_ned = rot_from_euler(0.0, 0.0, yaw)
        # A·R·B (see frames.py): rows 1 and 2 swapped, row 3 negated; columns 2 and 3 negated.
        r_enu = np.array([r_ned[1], r_ned[0], -r_ned[2]]) * np.array([1.0, -1.0, -1.0])
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, r_enu.reshape(9))
        d.qpos[3:7] = q
        self.thrust = [self.af.hover_thrust] * 4
        mujoco.mj_forward(self.model, d)

    def set_plates(self, r) -> None:
        lim = self.af.travel
        for k in range(2):
            self.data.qpos[self.qadr[k]] = min(max(r[k], -lim), lim)
            self.data.qvel[self.vadr[k]] = 0.0
        mujoco.mj_forward(self.model, self.data)

    # -- state --------------------------------------------------------------------------
    def rot_ned(self) -> np.ndarray:
        """Body-to-world rotation, NED/FRD."""
        mujoco.mju_quat2Mat(self._r, self.data.qpos[3:7])
        r = self._r.reshape(3, 3)
        # A·R·B: swap the first two rows, negate the third; negate columns 2 and 3.
        return np.array([r[1], r[0], -r[2]]) * np.array([1.0, -1.0, -1.0])

    def measured_tuple(self):
        """(pos NED, vel NED, (roll, pitch, yaw), ω FRD, plate positions, plate velocities)."""
        q, v = self.data.qpos, self.data.qvel
        if self.measure == "com":
            d = self.data
            # Derived quantities (subtree COM and its velocity) for the current qpos/qvel,
            # whatever mj_step left behind.
            mujoco.mj_forward(self.model, d)
            mujoco.mj_subtreeVel(self.model, d)
            c, cv = d.subtree_com[self.shell], d.subtree_linvel[self.shell]
            pos, vel = (c[1], c[0], -c[2]), (cv[1], cv[0], -cv[2])
        else:
            pos = (q[1], q[0], -q[2])
            vel = (v[1], v[0], -v[2])
        omega = (v[3], -v[4], -v[5])
        euler = euler_zyx(self.rot_ned())
        plates = (q[self.qadr[0]], q[self.qadr[1]])
        plate_vel = (v[self.vadr[0]], v[self.vadr[1]])
        return pos, vel, euler, omega, plates, plate_vel

    def com_frd(self) -> tuple[float, float, float]:
        """The whole vehicle's COM in the body frame as MuJoCo computes it from its bodies
        (``subtree_com`` of the shell), FRD, m: an independent check of the COM formula."""
        d = self.data
        # Position-derived quantities for the current qpos, whatever mj_step left behind.
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        c_world = d.subtree_com[self.shell] - d.xpos[self.shell]
        c_flu = d.xmat[self.shell].reshape(3, 3).T @ c_world
        return (c_flu[0], -c_flu[1], -c_flu[2])

    def quat_ned(self) -> np.ndarray:
        """Attitude quaternion (w, x, y, z), body FRD to world NED."""
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, self.rot_ned().reshape(9))
        return q

    def snapshot(self, row: np.ndarray, cols: dict[str, int]) -> None:
        """Writes the state into a trace row (the columns of :mod:`validation.scenario`)."""
        pos, vel, euler, omega, plates, plate_vel = self.measured_tuple()
        row[1:4], row[4:7], row[7:10], row[10:13], row[13:15] = pos, vel, euler, omega, plates
        row[cols["ep1_vel_mps"]], row[cols["ep2_vel_mps"]] = plate_vel
        c = self.com_frd()
        row[cols["com_x_m"]], row[cols["com_y_m"]], row[cols["com_z_m"]] = c
        row[cols["qw"] : cols["qz"] + 1] = self.quat_ned()

    # -- stepping -----------------------------------------------------------------------
    def step(self, thrust_cmd, plate_force) -> None:
        """One RK4 step under the commanded thrusts (clamped to the motor range and passed
        through the first-order motor lag, as svquad's plant does) and plate forces."""
        af = self.af
        alpha = 1.0 - math.exp(-self.dt / af.motor_tau) if af.motor_tau > 0.0 else 1.0
        for i in range(4):
            c = thrust_cmd[i] if math.isfinite(thrust_cmd[i]) else 0.0
            c = min(max(c, af.thrust_min), af.thrust_max)
            self.thrust[i] += (c - self.thrust[i]) * alpha
        self.plate_force = [f if math.isfinite(f) else 0.0 for f in plate_force]
        ctrl = self.data.ctrl
        ctrl[0:4] = self.thrust
        ctrl[4:6] = self.plate_force
        if af.drag_lin > 0.0:
            # The drag actuators' "velocity target" is the wind, ENU.
            if self.winds is None:
                wn, we, wd = af.wind_ned
            elif self.steps < len(self.winds):
                wn, we, wd = self.winds[self.steps]
            else:
                raise RuntimeError(f"no wind given for step {self.steps + 1}")
            ctrl[6:9] = (we, wn, -wd)
        mujoco.mj_step(self.model, self.data)
        self.steps += 1
        if self.data.qpos[2] <= 0.0:
            raise RuntimeError(
                f"the vehicle reached the ground at t = {self.data.time:.3f} s; "
                "the MuJoCo model has none (start higher)"
            )
