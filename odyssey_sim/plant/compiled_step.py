"""The plant step loop compiled with numba, calling MuJoCo's C API through ctypes.

One Python call runs ``K`` physics steps of exactly the loop of
:meth:`odyssey_sim.plant.simulator.Simulator.step`::

    drive rate commands (slew clip)  ->  mj_step1  ->  mj_fwdActuation
        ->  hydrodynamic generalized force into qfrc_applied  ->  mj_step2  [-> log row]

with the same floating-point operations in the same order as :meth:`Drive.rate` of every unit
and the
generated ``Hydrodynamics.apply`` (coefficients passed in as arrays, entries that the generated
code drops zeroed the same way), so the trajectory is the same bit for bit
(``tests/test_compiled_step.py``).

MuJoCo is reached through the wheel's own shared library (``libmujoco.so.*`` next to the
bindings, already loaded by them), with the ``mjModel*`` / ``mjData*`` pointers of
``MjModel._address`` / ``MjData._address``; every field the loop touches (``ctrl``, ``qpos``,
``qvel``, ``xmat``, ``qfrc_*``, ``actuator_force``, warning counters) is passed as the NumPy
view the bindings give, so no struct offsets are hard-coded. ``d.time`` has no array view:
the loop keeps its own copy advanced by ``+= timestep`` after each ``mj_step2``, the same
operation MuJoCo's integrator performs (checked against ``d.time`` after every call).

Limits: a MuJoCo *error* (not a warning) inside the loop would unwind
through compiled frames (none occurs for this model); the numba functions reference ctypes
function pointers, so they cannot be cached to disk and are compiled once per process
(~1–3 s). This module imports without numba: :data:`AVAILABLE` is then ``False`` and
:class:`CompiledStepper` raises :class:`ImportError` naming the missing package.
"""

from __future__ import annotations

import ctypes
import glob
import importlib.util
import os

import mujoco
import numpy as np

from odyssey_sim.errors import InputError

#: numba is an optional dependency (``pip install "odyssey-sim[fast]"``), imported on first use
#: only: importing it costs ~0.5 s, which a plain run must not pay.
AVAILABLE = importlib.util.find_spec("numba") is not None

__all__ = ["AVAILABLE", "CompiledStepper", "hydro_coefficients", "mujoco_library_path"]

#: Warnings that mean a blow-up (MuJoCo resets the data on them); same set as the simulator.
_BAD_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
)


def mujoco_library_path() -> str:
    """Path of the MuJoCo shared library shipped with the installed ``mujoco`` wheel."""
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco.so*"))) or sorted(
        glob.glob(os.path.join(folder, "libmujoco*.dylib"))
        + glob.glob(os.path.join(folder, "mujoco*.dll"))
    )
    if not found:
        raise ImportError(f"no MuJoCo shared library found next to the bindings in {folder}")
    return found[-1]


def _dense(matrix: np.ndarray) -> np.ndarray:
    """``matrix`` with the entries zeroed that the generated ``apply`` drops (``_lin``)."""
    out = np.array(matrix, dtype=float)
    scale = float(np.abs(out).max()) if out.size else 0.0
    if scale > 0:
        out[np.abs(out) <= 1e-14 * scale] = 0.0
    else:
        out[:] = 0.0
    return np.ascontiguousarray(out)


def hydro_coefficients(hydro) -> dict[str, np.ndarray]:
    """The coefficient arrays of a :class:`~odyssey_sim.plant.hydrodynamics.Hydrodynamics`,
    in the form the compiled loop takes (MuJoCo body frame)."""
    sw = hydro.switches
    fins = np.array(hydro.fins if sw.fin_lift else (), dtype=float).reshape(-1, 2)
    restoring = sw.buoyancy and hydro.restoring_mj is not None
    flags = np.array(
        [sw.added_mass, sw.damping, len(fins) > 0, sw.buoyancy, restoring], dtype=np.int64
    )
    scal = np.array([hydro.buoyancy_force, *hydro.cb_mj, *hydro.current_world_mj], dtype=float)
    return {
        "flags": flags,
        "scalars": scal,
        "fins": np.ascontiguousarray(fins),
        "restoring": _dense(hydro.restoring_mj) if restoring else np.zeros((6, 3)),
        "m_added": _dense(hydro.m_added),
        "m_added_c": _dense(hydro.m_added[:, :3]),
        "d_linear": _dense(hydro.d_linear),
        "d_quadratic": np.ascontiguousarray(hydro.d_quadratic, dtype=float),
        "m_total_inv": _dense(hydro.m_total_inv),
    }


def _build_kernel():
    """Compile the step loop (called once, on first use)."""
    import numba

    lib = ctypes.CDLL(mujoco_library_path())
    fns = []
    for name in ("mj_step1", "mj_fwdActuation", "mj_step2"):
        f = getattr(lib, name)
        f.argtypes = [ctypes.c_uint64, ctypes.c_uint64]  # mjModel*, mjData* (64-bit pointers)
        f.restype = None
        fns.append(f)
    step1, fwd_actuation, step2 = fns

    @numba.njit(cache=False, fastmath=False, error_model="numpy")
    def run(  # noqa: PLR0913 - one flat signature for the compiled loop
        m_ptr,
        d_ptr,
        nsteps,
        t,
        dt,
        drives,
        hinge_qpos,
        hull,
        servo_mode,
        servo_par,
        ctrl,
        qpos,
        qvel,
        xmat,
        qfrc_actuator,
        qfrc_passive,
        qfrc_bias,
        qfrc_applied,
        actuator_force,
        warn_number,
        bad_warnings,
        ext,
        flags,
        scal,
        fins,
        rest,
        ma,
        ma_c,
        dl,
        dq,
        minv,
        log_on,
        log_every,
        log_rows,
        log_pending,
        log_t,
        log_qpos,
        log_qvel,
        log_force,
    ):
        nv = qvel.shape[0]
        nq = qpos.shape[0]
        nu_ = actuator_force.shape[0]
        added, damping, fin, buoy = flags[0] != 0, flags[1] != 0, flags[2] != 0, flags[3] != 0
        restoring = flags[4] != 0
        b_force = scal[0]
        bx, by, bz = scal[1], scal[2], scal[3]
        cx, cy, cz = scal[4], scal[5], scal[6]
        n_units = drives.shape[0]
        warn0 = 0
        for w in bad_warnings:
            warn0 += warn_number[w]
        nu_r = np.empty(6)
        mom = np.empty(6)
        g = np.empty(6)
        b = np.empty(nv)
        a = np.empty(nv)
        rows = log_rows
        pending = log_pending
        done = 0
        for _ in range(nsteps):
            # ---- Drive.rate of every unit; servo_par rows: angle_ref, rate_ref, t_cmd, kp, limit
            for k in range(n_units):
                a_ref = servo_par[k, 0]
                a_rate = servo_par[k, 1]
                t_cmd = servo_par[k, 2]
                kp = servo_par[k, 3]
                limit = servo_par[k, 4]
                if servo_mode[k] == 0:
                    rate = a_rate
                else:
                    ref = a_ref + a_rate * (t - t_cmd)
                    rate = a_rate + kp * (ref - qpos[hinge_qpos[k]])
                if rate > limit:
                    rate = limit
                elif rate < -limit:
                    rate = -limit
                ctrl[drives[k]] = rate
            step1(m_ptr, d_ptr)
            fwd_actuation(m_ptr, d_ptr)
            # ---- Hydrodynamics.apply (same operation order as the generated code) ----
            r00 = xmat[hull, 0]
            r01 = xmat[hull, 1]
            r02 = xmat[hull, 2]
            r10 = xmat[hull, 3]
            r11 = xmat[hull, 4]
            r12 = xmat[hull, 5]
            r20 = xmat[hull, 6]
            r21 = xmat[hull, 7]
            r22 = xmat[hull, 8]
            wx, wy, wz = qvel[3], qvel[4], qvel[5]
            dx = qvel[0] - cx
            dy = qvel[1] - cy
            dz = qvel[2] - cz
            ur = r00 * dx + r10 * dy + r20 * dz
            vr = r01 * dx + r11 * dy + r21 * dz
            wr = r02 * dx + r12 * dy + r22 * dz
            nu_r[0] = ur
            nu_r[1] = vr
            nu_r[2] = wr
            nu_r[3] = wx
            nu_r[4] = wy
            nu_r[5] = wz
            for i in range(6):
                g[i] = ext[i]
            if added:
                for i in range(6):
                    s = 0.0
                    for j in range(6):
                        s += ma[i, j] * nu_r[j]
                    mom[i] = s
                px, py, pz, hx, hy, hz = mom[0], mom[1], mom[2], mom[3], mom[4], mom[5]
                g[0] -= wy * pz - wz * py
                g[1] -= wz * px - wx * pz
                g[2] -= wx * py - wy * px
                g[3] -= (wy * hz - wz * hy) + (vr * pz - wr * py)
                g[4] -= (wz * hx - wx * hz) + (wr * px - ur * pz)
                g[5] -= (wx * hy - wy * hx) + (ur * py - vr * px)
                c0 = wy * wr - wz * vr
                c1 = wz * ur - wx * wr
                c2 = wx * vr - wy * ur
                for i in range(6):
                    g[i] += ma_c[i, 0] * c0 + ma_c[i, 1] * c1 + ma_c[i, 2] * c2
            if damping:
                for i in range(6):
                    s = 0.0
                    for j in range(6):
                        s += dl[i, j] * nu_r[j]
                    g[i] -= s + dq[i] * abs(nu_r[i]) * nu_r[i]
            if fin:
                for k in range(fins.shape[0]):
                    fin_gain = fins[k, 0]
                    fin_x = fins[k, 1]
                    fz = -fin_gain * abs(ur) * (wr - fin_x * wy)
                    g[2] += fz
                    g[4] -= fin_x * fz
            if buoy:
                fbx = b_force * r20
                fby = b_force * r21
                fbz = b_force * r22
                g[0] += fbx
                g[1] += fby
                g[2] += fbz
                g[3] += by * fbz - bz * fby
                g[4] += bz * fbx - bx * fbz
                g[5] += bx * fby - by * fbx
            if restoring:  # waterplane G: heave, roll, pitch from the floating equilibrium
                ez = -qpos[2]
                ephi = np.arctan2(r21, r22)
                eth = np.arcsin(min(1.0, max(-1.0, r20)))
                for i in range(6):
                    g[i] -= rest[i, 0] * ez + rest[i, 1] * ephi + rest[i, 2] * eth
            f0 = qfrc_actuator[0] + qfrc_passive[0] - qfrc_bias[0]
            f1 = qfrc_actuator[1] + qfrc_passive[1] - qfrc_bias[1]
            f2 = qfrc_actuator[2] + qfrc_passive[2] - qfrc_bias[2]
            b[0] = r00 * f0 + r10 * f1 + r20 * f2 + g[0]
            b[1] = r01 * f0 + r11 * f1 + r21 * f2 + g[1]
            b[2] = r02 * f0 + r12 * f1 + r22 * f2 + g[2]
            for i in range(3, 6):
                b[i] = (qfrc_actuator[i] + qfrc_passive[i] - qfrc_bias[i]) + g[i]
            for i in range(6, nv):
                b[i] = qfrc_actuator[i] + qfrc_passive[i] - qfrc_bias[i]
            for i in range(nv):
                s = 0.0
                for j in range(nv):
                    s += minv[i, j] * b[j]
                a[i] = s
            q = mom  # reuse the buffer: mom is not needed any more
            for i in range(6):
                s = 0.0
                for j in range(6):
                    s += ma[i, j] * a[j]
                q[i] = g[i] - s
            qfrc_applied[0] = r00 * q[0] + r01 * q[1] + r02 * q[2]
            qfrc_applied[1] = r10 * q[0] + r11 * q[1] + r12 * q[2]
            qfrc_applied[2] = r20 * q[0] + r21 * q[1] + r22 * q[2]
            qfrc_applied[3] = q[3]
            qfrc_applied[4] = q[4]
            qfrc_applied[5] = q[5]
            for i in range(6, nv):
                qfrc_applied[i] = 0.0
            step2(m_ptr, d_ptr)
            t += dt
            done += 1
            warn = 0
            for w in bad_warnings:
                warn += warn_number[w]
            if warn != warn0:  # MuJoCo reset the data: stop at the last good row
                break
            if log_on:
                pending += 1
                if pending == log_every:
                    log_t[rows] = t
                    for i in range(nq):
                        log_qpos[rows, i] = qpos[i]
                    for i in range(nv):
                        log_qvel[rows, i] = qvel[i]
                    for i in range(nu_):
                        log_force[rows, i] = actuator_force[i]
                    rows += 1
                    pending = 0
        return done, rows, pending, t

    return run


_KERNEL = None


def _kernel():
    global _KERNEL
    if _KERNEL is None:
        if not AVAILABLE:
            raise ImportError(
                "odyssey_sim.plant.compiled_step needs numba (pip install 'numba>=0.68')"
            )
        _KERNEL = _build_kernel()
    return _KERNEL


class CompiledStepper:
    """Run :meth:`Simulator.step` 's loop compiled, on an existing :class:`Simulator`.

    It reads the simulator's current command (servo reference, rate, command time) and
    hydrodynamic coefficients at each :meth:`step` call, so it can be interleaved with
    ``sim.apply_command``, ``sim.set_body_wrench`` and ``sim.reset``. Same signature and
    divergence behaviour as ``Simulator.step``.
    """

    def __init__(self, sim) -> None:
        self.sim = sim
        self._run = _kernel()
        m, d = sim.model, sim.data
        self._m_ptr = int(m._address)
        self._d_ptr = int(d._address)
        self._coef = hydro_coefficients(sim.hydro)
        self._xmat = d.xmat  # (nbody, 9) view
        self._bad = np.array(_BAD_WARNINGS, dtype=np.int64)
        self._drives = np.array([u.drive_id for u in sim.units], dtype=np.int64)
        self._hinges = np.array([u.qpos for u in sim.units], dtype=np.int64)
        self._empty2 = np.empty((0, 0))
        self._empty1 = np.empty(0)

    def _servo(self) -> tuple[np.ndarray, np.ndarray]:
        """Per unit: the drive's mode (0 rate, 1 angle ramp) and its parameters."""
        drives = [u.drive for u in self.sim.units]
        mode = np.array([int(dr.angle_ref is not None) for dr in drives], dtype=np.int64)
        par = np.array(
            [
                [
                    0.0 if dr.angle_ref is None else dr.angle_ref,
                    dr.rate_ref,
                    dr.t_cmd,
                    dr.kp,
                    dr.limit,
                ]
                for dr in drives
            ],
            dtype=float,
        ).reshape(len(drives), 5)
        return mode, par

    def step(self, nsteps: int = 1, log=None) -> None:
        """Advance ``nsteps`` physics steps (see :meth:`Simulator.step`)."""
        if isinstance(nsteps, bool) or not isinstance(nsteps, (int, np.integer)) or nsteps < 0:
            raise InputError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        sim = self.sim
        d, c = sim.data, self._coef
        mode, par = self._servo()
        if log is None:
            log_on, every, rows, pending = False, 1, 0, 0
            lt, lq, lv, lf = self._empty1, self._empty2, self._empty2, self._empty2
        else:
            log_on, every, rows, pending = True, log.every, log.rows, log.pending
            lt, lq, lv, lf = log.t, log.qpos, log.qvel, log.force
            if rows + (pending + nsteps) // every > lt.shape[0]:
                raise InputError("the step log is too small for this many steps")
        t0 = float(d.time)
        done, rows, pending, t_end = self._run(
            self._m_ptr,
            self._d_ptr,
            int(nsteps),
            t0,
            sim.dt,
            self._drives,
            self._hinges,
            int(sim.hydro.hull_id),
            mode,
            par,
            d.ctrl,
            d.qpos,
            d.qvel,
            self._xmat,
            d.qfrc_actuator,
            d.qfrc_passive,
            d.qfrc_bias,
            d.qfrc_applied,
            d.actuator_force,
            d.warning.number,
            self._bad,
            sim.hydro.external_wrench,
            c["flags"],
            c["scalars"],
            c["fins"],
            c["restoring"],
            c["m_added"],
            c["m_added_c"],
            c["d_linear"],
            c["d_quadratic"],
            c["m_total_inv"],
            log_on,
            every,
            rows,
            pending,
            lt,
            lq,
            lv,
            lf,
        )
        if log is not None:
            log.rows, log.pending = int(rows), int(pending)
        sim._check_divergence()
        # MuJoCo advances d.time by the same "+= timestep" the loop mirrors
        if done == nsteps and d.time != t_end:
            raise RuntimeError(f"compiled step lost time sync: {d.time!r} vs {t_end!r}")
