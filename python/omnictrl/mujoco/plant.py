"""A loaded MuJoCo robot: state in the controller's coordinates, torques, disturbance.

:class:`MujocoRobot` wraps an ``MjModel``/``MjData`` pair built from
:func:`omnictrl.mujoco.model.build_model` and speaks the controller's
language: ``pose()`` and ``velocity()`` return ``q = (x, y, theta)`` and the
body-frame ``V = (vx, vy, omega)`` read from ``qpos``/``qvel`` (not from the
sensors, which hold the values from before the last substep), ``apply``
sets the wheel torques and a body-frame force/torque, ``place`` puts the
robot at a pose with a velocity, settled on its wheels with its wheels and
rollers spinning as the velocity requires.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .layout import Wheel, rigid_body_model
from .model import ModelGeometry, ModelOptions, build_model, model_geometry

__all__ = ["MujocoRobot"]

FloatArray = NDArray[np.float64]


def _mujoco() -> Any:
    from . import gl

    return gl.import_mujoco()


class MujocoRobot:
    """The robot in MuJoCo, read and driven in the controller's coordinates.

    Parameters
    ----------
    plant : Mapping or object
        Plant parameters ``m, L, r, Iv, Iw, c, n``.
    options : ModelOptions, optional
        Model options.
    tau_min, tau_max : sequence of N float, optional
        Torque limits per wheel (the actuators' control range).
    wheels : str or sequence of Wheel, optional
        Wheel layout (``"kiwi"``, the default, ``"omni4"``, ``"mecanum4"``
        or 3 to 8 :class:`omnictrl.mujoco.layout.Wheel`).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The MuJoCo model and its state.
    geometry : ModelGeometry
        The numbers the model was built from.
    xml : str
        The MJCF text.
    """

    def __init__(
        self,
        plant: Any,
        *,
        options: ModelOptions | None = None,
        tau_min: Sequence[float] | None = None,
        tau_max: Sequence[float] | None = None,
        wheels: str | Sequence[Wheel] | None = None,
    ) -> None:
        mujoco = _mujoco()
        opts = options if options is not None else ModelOptions()
        if tau_min is not None and tau_max is not None:
            opts = opts.with_(
                tau_min=tuple(float(v) for v in tau_min), tau_max=tuple(float(v) for v in tau_max)
            )
        self.options: ModelOptions = opts
        self.geometry: ModelGeometry = model_geometry(plant, opts, wheels=wheels)
        self.wheels: tuple[Wheel, ...] = self.geometry.wheels
        #: Number of wheels N.
        self.n_wheels: int = len(self.wheels)
        self.xml: str = build_model(plant, options=opts, wheels=self.wheels)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self._mj = mujoco
        m = self.model
        obj = mujoco.mjtObj
        self.chassis_id = mujoco.mj_name2id(m, obj.mjOBJ_BODY, "chassis")
        self.floor_id = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, "floor")
        nw = self.n_wheels
        self.wheel_dof = np.array(
            [
                m.jnt_dofadr[mujoco.mj_name2id(m, obj.mjOBJ_JOINT, f"wheel{i + 1}")]
                for i in range(nw)
            ]
        )
        n = self.geometry.rollers.n
        self.roller_dof = np.array(
            [
                [
                    m.jnt_dofadr[mujoco.mj_name2id(m, obj.mjOBJ_JOINT, f"wheel{i + 1}_roller{k}")]
                    for k in range(n)
                ]
                for i in range(nw)
            ]
        )
        self.roller_geom_wheel = np.full(m.ngeom, -1, dtype=np.int64)
        for i in range(nw):
            for k in range(n):
                gid = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, f"wheel{i + 1}_roller{k}")
                self.roller_geom_wheel[gid] = i
        self._yaw = 0.0
        p = self.geometry.plant
        #: The rigid-body model of the wheels (``J, M, B, A, C``, see
        #: :func:`omnictrl.mujoco.layout.rigid_body_model`).
        self.rigid_body: dict[str, Any] = rigid_body_model(self.wheels, p)
        jac = self.rigid_body["J"]
        self._rolling = np.array([w.rolling_direction for w in self.wheels])  # e_i, (N, 2)
        self._lever = np.array([w.radius * jac[i, 2] for i, w in enumerate(self.wheels)])
        self._radius = np.array([w.radius for w in self.wheels])
        if self.geometry.name == "kiwi":
            d1 = 3.0 * p["Iw"] + 2.0 * p["m"] * p["r"] ** 2
            d2 = 3.0 * p["Iw"] * p["L"] ** 2 + p["Iv"] * p["r"] ** 2
            mass = np.diag([d1 / (2.0 * p["r"] ** 2)] * 2 + [d2 / p["r"] ** 2])
        else:
            mass = np.array(self.rigid_body["M"], dtype=np.float64)
        #: The effective mass matrix ``M = diag(m, m, Iv) + Iw J^T J`` (kg,
        #: kg m^2) that turns an acceleration disturbance into a force and
        #: torque with the ideal plant's effect (kiwi: ``diag(D1 / (2 r^2),
        #: D1 / (2 r^2), D2 / r^2)``).
        self.effective_matrix: FloatArray = mass
        #: Its translational and yaw diagonal entries.
        self.effective_mass: float = float(mass[0, 0])
        self.effective_inertia: float = float(mass[2, 2])

    # -- reading ----------------------------------------------------------

    @property
    def time(self) -> float:
        """MuJoCo's simulation time, s."""
        return float(self.data.time)

    def yaw(self) -> float:
        """Heading theta of the chassis, rad, continuous across +-pi."""
        w, x, y, z = self.data.qpos[3:7]
        raw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        turns = round((self._yaw - raw) / (2.0 * math.pi))
        self._yaw = raw + 2.0 * math.pi * turns
        return self._yaw

    def pose(self) -> list[float]:
        """``q = (x, y, theta)`` of the chassis centre."""
        qpos = self.data.qpos
        return [float(qpos[0]), float(qpos[1]), self.yaw()]

    def velocity(self, theta: float | None = None) -> list[float]:
        """Body-frame ``V = (vx, vy, omega)``: the planar velocity rotated by ``-theta``.

        Parameters
        ----------
        theta : float, optional
            Heading to rotate by (default: the current one).

        Returns
        -------
        list of float
        """
        qpos = self.data.qpos
        qvel = self.data.qvel
        th = self.yaw() if theta is None else theta
        c, s = math.cos(th), math.sin(th)
        vx, vy = float(qvel[0]), float(qvel[1])
        w, x, y, _z = qpos[3:7]
        # world z component of the body-frame angular velocity: third row of R
        r20 = 2.0 * (x * _z - w * y)
        r21 = 2.0 * (y * _z + w * x)
        r22 = 1.0 - 2.0 * (x * x + y * y)
        omega = float(r20 * qvel[3] + r21 * qvel[4] + r22 * qvel[5])
        return [c * vx + s * vy, -s * vx + c * vy, omega]

    def state(self) -> tuple[list[float], list[float]]:
        """``(q, V)`` at the current time."""
        q = self.pose()
        return q, self.velocity(q[2])

    def height(self) -> float:
        """Height of the chassis origin (the axle plane) above the floor, m."""
        return float(self.data.qpos[2])

    def tilt(self) -> float:
        """Angle between the chassis z axis and the vertical, rad."""
        _w, x, y, _z = self.data.qpos[3:7]
        r22 = 1.0 - 2.0 * (x * x + y * y)
        return float(math.acos(max(-1.0, min(1.0, r22))))

    def wheel_contacts(self) -> list[int]:
        """Number of active roller-floor contacts of each wheel."""
        counts = [0] * self.n_wheels
        d = self.data
        for j in range(d.ncon):
            con = d.contact[j]
            if con.exclude:
                continue
            for gid in (con.geom1, con.geom2):
                wheel = self.roller_geom_wheel[gid]
                if wheel >= 0:
                    counts[wheel] += 1
        return counts

    def wheel_speeds(self) -> FloatArray:
        """Wheel angular velocities ``w_i``, rad/s."""
        return np.array(self.data.qvel[self.wheel_dof], dtype=np.float64)

    def wheel_slip(self) -> FloatArray:
        """Slip of each wheel along its drive direction, m/s.

        ``r_i w_i - (e_i . v + (p_ix e_iy - p_iy e_ix) omega)`` with ``e_i =
        d_i + tan(gamma_i) a_i``: zero for rolling without slip (kiwi:
        ``r w_i - (d_i . v + L omega)``, the corrected model's wheel
        kinematics), with ``v`` and ``omega`` the chassis' body-frame velocity.

        Returns
        -------
        ndarray, shape (N,)
        """
        vx, vy, om = self.velocity()
        w = np.asarray(self.data.qvel[self.wheel_dof], dtype=np.float64)
        e = self._rolling
        slip: FloatArray = self._radius * w - (e[:, 0] * vx + e[:, 1] * vy + self._lever * om)
        return slip

    # -- driving ----------------------------------------------------------

    def apply(
        self, tau: Sequence[float], d_body: Sequence[float] | None = None, theta: float = 0.0
    ) -> None:
        """Set the motor torques and the disturbance for the next steps.

        Parameters
        ----------
        tau : sequence of N float
            Motor torques, N m (the actuators multiply by the gear ``n``).
        d_body : sequence of 3 float, optional
            Disturbance as a body-frame acceleration ``(ax, ay, alpha)``; it
            is applied to the chassis as the force and torque
            ``effective_matrix @ (ax, ay, alpha)`` (kiwi: ``(effective_mass * ax,
            effective_mass * ay, effective_inertia * alpha)``) rotated into
            the world frame.
        theta : float
            Heading used for that rotation, rad.
        """
        self.data.ctrl[: self.n_wheels] = tau
        if d_body is not None:
            c, s = math.cos(theta), math.sin(theta)
            mass = self.effective_matrix
            if self.geometry.name == "kiwi":
                fx = self.effective_mass * d_body[0]
                fy = self.effective_mass * d_body[1]
                mz = self.effective_inertia * d_body[2]
            else:
                fx, fy, mz = (float(f) for f in mass @ np.asarray(d_body, dtype=np.float64))
            xfrc = self.data.xfrc_applied[self.chassis_id]
            xfrc[0] = c * fx - s * fy
            xfrc[1] = s * fx + c * fy
            xfrc[5] = mz

    def step(self, n: int = 1) -> None:
        """Advance ``n`` MuJoCo time steps."""
        self._mj.mj_step(self.model, self.data, nstep=int(n))

    def place(
        self,
        q: Sequence[float],
        v: Sequence[float],
        *,
        settle_time: float = 0.3,
    ) -> None:
        """Put the robot at pose ``q`` with body velocity ``v``, resting on its wheels.

        The robot is dropped at rest at ``q`` and left to settle for
        ``settle_time`` (the contacts compress to their equilibrium), then
        its planar pose is reset to ``q`` exactly and the chassis, wheel and
        roller velocities are set consistent with ``v`` (wheels
        ``w = J V``, kiwi ``r w_i = d_i . v + L omega``; rollers spinning with
        the velocity of their wheel's centre along its axle ``a_i``, ``-(v_i .
        a_i) / (b cos gamma_i)``), so that t = 0 starts without an impact.
        MuJoCo's clock is reset to 0.

        Parameters
        ----------
        q : sequence of 3 float
            Pose (x, y, theta).
        v : sequence of 3 float
            Body-frame velocity (vx, vy, omega).
        settle_time : float
            Settling time before t = 0, s.
        """
        mj = self._mj
        m, d = self.model, self.data
        mj.mj_resetData(m, d)
        x0, y0, th0 = (float(a) for a in q)
        d.qpos[0:3] = [x0, y0, self.geometry.plant["r"] + 2e-4]
        d.qpos[3:7] = [math.cos(0.5 * th0), 0.0, 0.0, math.sin(0.5 * th0)]
        self._yaw = th0
        d.ctrl[:] = 0.0
        d.xfrc_applied[:] = 0.0
        n_settle = max(1, round(settle_time / m.opt.timestep))
        mj.mj_step(m, d, nstep=n_settle)
        # planar pose back to q exactly, keeping the settled height and tilt
        w, x, y, z = d.qpos[3:7]
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        dz = 0.5 * (th0 - yaw)
        rot = np.array([math.cos(dz), 0.0, 0.0, math.sin(dz)])
        quat = np.empty(4)
        mj.mju_mulQuat(quat, rot, np.array(d.qpos[3:7]))
        d.qpos[3:7] = quat / np.linalg.norm(quat)
        d.qpos[0:2] = [x0, y0]
        self._yaw = th0
        # velocities consistent with v
        vx, vy, om = (float(a) for a in v)
        c, s = math.cos(th0), math.sin(th0)
        d.qvel[:] = 0.0
        d.qvel[0:2] = [c * vx - s * vy, s * vx + c * vy]
        # body-frame angular velocity whose world z component is om
        mat = np.empty(9)
        mj.mju_quat2Mat(mat, d.qpos[3:7])
        d.qvel[3:6] = mat.reshape(3, 3).T @ np.array([0.0, 0.0, om])
        p = self.geometry.plant
        r, ell = p["r"], p["L"]
        kiwi = self.geometry.name == "kiwi"
        jac = self.rigid_body["J"]
        for i, wheel in enumerate(self.wheels):
            (dx, dy), (px, py) = wheel.direction, wheel.position
            b = self.geometry.parts[i].rollers.cross_radius
            if kiwi:
                d.qvel[self.wheel_dof[i]] = (dx * vx + dy * vy + ell * om) / r
            else:
                d.qvel[self.wheel_dof[i]] = jac[i, 0] * vx + jac[i, 1] * vy + jac[i, 2] * om
            # velocity of the wheel centre along its axle a_i = z x d_i
            lateral = -dy * vx + dx * vy + om * (px * dx + py * dy)
            spin = -lateral / b
            if wheel.roller_angle != 0.0:
                spin /= math.cos(wheel.roller_angle)
            d.qvel[self.roller_dof[i]] = spin
        d.time = 0.0
        mj.mj_forward(m, d)
