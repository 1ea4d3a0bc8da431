"""The numba kernel of :mod:`odyssey_sim.plant.compiled_step` (imported only on first use).

Importing this module imports numba (~0.5 s) and loads MuJoCo's shared library process-wide so
the kernel links ``mj_step1``, ``mj_fwdActuation`` and ``mj_step2`` by symbol name
(``ExternalFunction``). Being a module-level function with no closure, numba caches its
machine code on disk (``cache=True``): compiled once (~3 s), loaded by later processes. The
loop and what it computes are documented in :mod:`odyssey_sim.plant.compiled_step`.
"""

from __future__ import annotations

import math

import llvmlite.binding as llvm
import numba
import numpy as np
from numba import types

from odyssey_sim.plant.compiled_step import mujoco_library_path

llvm.load_library_permanently(mujoco_library_path())
_SIG = types.void(types.uint64, types.uint64)  # (const mjModel*, mjData*)
step1 = types.ExternalFunction("mj_step1", _SIG)
fwd_actuation = types.ExternalFunction("mj_fwdActuation", _SIG)
step2 = types.ExternalFunction("mj_step2", _SIG)


@numba.njit(cache=True, fastmath=False, error_model="numpy")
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
    fb_on,
    fb_gain,
    fb_limit,
    fb_ctrl,
    fb_out,
    fb_row,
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
    fb_bad = False
    n_fb = fb_gain.shape[0]
    xs = np.empty(6)
    for _ in range(nsteps):
        if fb_on:  # ---- LinearFeedback.evaluate on paper_state (same operation order) ----
            w_, x_, y_, z_ = qpos[3], qpos[4], qpos[5], qpos[6]
            n2 = w_ * w_ + x_ * x_ + y_ * y_ + z_ * z_
            q20 = 2 * (x_ * z_ - w_ * y_) / n2
            q21 = 2 * (y_ * z_ + w_ * x_) / n2
            q22 = 1 - 2 * (x_ * x_ + y_ * y_) / n2
            phi_ = math.atan2(q21, q22)
            xs[0] = qpos[0]
            xs[1] = -qpos[2]
            xs[2] = -math.asin(min(1.0, max(-1.0, -q20)))
            xs[3] = qvel[0]
            xs[4] = -qvel[2]
            xs[5] = -qvel[4] * math.cos(phi_) - -qvel[5] * math.sin(phi_)
            sq = 0.0
            for i in range(n_fb):
                s = 0.0
                for j in range(6):
                    s += fb_gain[i, j] * xs[j]
                fb_out[fb_row, i] = -s
                sq += s * s
            if fb_limit > 0.0:
                mag = math.sqrt(sq)
                if mag > fb_limit:
                    for i in range(n_fb):
                        fb_out[fb_row, i] = fb_out[fb_row, i] * (fb_limit / mag)
            for i in range(n_fb):
                v = fb_out[fb_row, i]
                if not math.isfinite(v):
                    fb_bad = True
                ctrl[fb_ctrl[i]] = v
            if fb_bad:  # a non-finite command ends the run before it is applied
                break
            fb_row += 1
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
                fin_x = fins[k, 2]
                wf = wr - fin_x * wy
                fz = -(fins[k, 0] * abs(ur) + fins[k, 1] * abs(wf)) * wf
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
    return done, rows, pending, t, fb_row, fb_bad
