"""The numba source of the compiled step loop (:mod:`odyssey_sim.plant.compiled_step`).

Imported only to *compile* the loop (importing numba costs ~0.2 s, compiling ~3 s): a process
that finds the machine code in the cache never imports this module or numba. :func:`build`
compiles :func:`run` as a C-callable function (``numba.cfunc``) of three record pointers, the
layouts of :mod:`odyssey_sim.plant.compiled_step`:

* ``Coefficients`` — the vehicle's hydrodynamic coefficients, one structure;
* ``Views`` — where the MuJoCo fields the loop touches live (addresses of the bindings' NumPy
  views, so no struct offset is hard-coded), and the per-unit drive indices;
* ``Call`` — this call's steps, time, drive commands, log and feedback; the loop writes its
  results (steps done, rows, time, ...) back into it.

The loop is split into the helpers below, each the twin of one piece of the NumPy reference
(same floating-point operations in the same order, so the trajectory is the same bit for bit):
:func:`drive_rates` (:meth:`Drive.rate`), :func:`feedback` (:meth:`LinearFeedback.evaluate` on
:func:`~odyssey_sim.plant.state.paper_state`), :func:`hydro_wrench`
(:meth:`Hydrodynamics.wrench`), :func:`rotating_force` (the rotating disturbance,
:meth:`Hydrodynamics._add_rotating_force`) and :func:`added_mass_solve`
(:meth:`Hydrodynamics.solve`). MuJoCo's ``mj_step1``, ``mj_fwdActuation`` and ``mj_step2``
are linked by symbol name from the wheel's shared library, loaded process-wide.
"""

from __future__ import annotations

import math

import llvmlite.binding as llvm
import numba
from numba import carray, types
from numba.extending import intrinsic

from odyssey_sim.plant.compiled_step import CALL, COEFFICIENTS, VIEWS, mujoco_library_path

llvm.load_library_permanently(mujoco_library_path())
_SIG = types.void(types.uint64, types.uint64)  # (const mjModel*, mjData*)
step1 = types.ExternalFunction("mj_step1", _SIG)
fwd_actuation = types.ExternalFunction("mj_fwdActuation", _SIG)
step2 = types.ExternalFunction("mj_step2", _SIG)

_COEF = numba.from_dtype(COEFFICIENTS)
_VIEWS = numba.from_dtype(VIEWS)
_CALL = numba.from_dtype(CALL)
#: ``int64 run(const Coefficients*, const Views*, Call*)``; returns the steps done.
SIGNATURE = types.int64(types.CPointer(_COEF), types.CPointer(_VIEWS), types.CPointer(_CALL))
_JIT = {"error_model": "numpy", "fastmath": False, "inline": "always"}


def _pointer_intrinsic(dtype):
    """An intrinsic turning an int64 address into a typed pointer (for ``carray``)."""

    @intrinsic
    def as_pointer(typingctx, address):
        sig = types.CPointer(dtype)(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(dtype)))

        return sig, codegen

    return as_pointer


_f64 = _pointer_intrinsic(types.float64)
_i64 = _pointer_intrinsic(types.int64)
_i32 = _pointer_intrinsic(types.int32)


def f64(address, shape):
    return carray(_f64(address), shape)


def i64(address, shape):
    return carray(_i64(address), shape)


f64 = numba.njit(**_JIT)(f64)
i64 = numba.njit(**_JIT)(i64)


@numba.njit(**_JIT)
def _i32_at(address):
    return carray(_i32(address), (1,))[0]


@numba.njit(**_JIT)
def warnings_count(v):
    """Sum of MuJoCo's bad-state warning counters (it resets the data when one rises)."""
    total = 0
    for k in range(3):
        total += _i32_at(v.warnings[k])
    return total


@numba.njit(**_JIT)
def drive_rates(v, k, ctrl, qpos):
    """:meth:`odyssey_sim.plant.drive.Drive.rate` of every unit, written into ``ctrl``."""
    drives = i64(v.drives, (v.n_units,))
    hinges = i64(v.hinges, (v.n_units,))
    mode = i64(k.servo_mode, (v.n_units,))
    par = f64(k.servo_par, (v.n_units, 5))  # angle_ref, rate_ref, t_cmd, kp, limit
    t = k.t
    for u in range(v.n_units):
        a_rate = par[u, 1]
        if mode[u] == 0:
            rate = a_rate
        else:
            ref = par[u, 0] + a_rate * (t - par[u, 2])
            rate = a_rate + par[u, 3] * (ref - qpos[hinges[u]])
        limit = par[u, 4]
        if rate > limit:
            rate = limit
        elif rate < -limit:
            rate = -limit
        ctrl[drives[u]] = rate


@numba.njit(**_JIT)
def feedback(k, ctrl, qpos, qvel, xs):
    """``u = sat(-K x)`` on the paper state (:class:`FeedbackRun`), into ``ctrl`` and the
    feedback log; ``False`` for a non-finite command (then not applied)."""
    n_fb = k.fb_rows
    gain = f64(k.fb_gain, (n_fb, 6))
    ids = i64(k.fb_ctrl, (n_fb,))
    out = f64(k.fb_out + 8 * n_fb * k.fb_row, (n_fb,))
    # odyssey_sim.plant.state._pose_terms (the entries the paper state uses)
    w_, x_, y_, z_ = qpos[3], qpos[4], qpos[5], qpos[6]
    n2 = w_ * w_ + x_ * x_ + y_ * y_ + z_ * z_
    r20 = 2 * (x_ * z_ - w_ * y_) / n2
    r21 = 2 * (y_ * z_ + w_ * x_) / n2
    r22 = 1 - 2 * (x_ * x_ + y_ * y_) / n2
    phi = math.atan2(r21, r22)
    xs[0] = qpos[0]
    xs[1] = -qpos[2]
    xs[2] = -math.asin(min(1.0, max(-1.0, -r20)))
    xs[3] = qvel[0]
    xs[4] = -qvel[2]
    xs[5] = -qvel[4] * math.cos(phi) - -qvel[5] * math.sin(phi)
    # odyssey_sim.interfaces.LinearFeedback.evaluate
    sq = 0.0
    for i in range(n_fb):
        s = 0.0
        for j in range(6):
            s += gain[i, j] * xs[j]
        out[i] = -s
        sq += s * s
    limit = k.fb_limit
    if limit > 0.0:
        mag = math.sqrt(sq)
        if mag > limit:
            for i in range(n_fb):
                out[i] = out[i] * (limit / mag)
    ok = True
    for i in range(n_fb):
        if not math.isfinite(out[i]):
            ok = False
        ctrl[ids[i]] = out[i]
    return ok


@numba.njit(**_JIT)
def matvec(m, x, rows, cols, out):
    """``out = m x`` summed left to right from 0.0 (the reference's column accumulation)."""
    for i in range(rows):
        s = 0.0
        for j in range(cols):
            s += m[i, j] * x[j]
        out[i] = s


@numba.njit(**_JIT)
def hydro_wrench(c, rot, qpos, qvel, ext, nu_r, g, act, fl):
    """:meth:`Hydrodynamics.wrench` plus the external wrench, into ``g`` (and ``nu_r``);
    ``act`` the actuator activations, ``fl`` scratch for the flow point's velocity."""
    wx, wy, wz = qvel[3], qvel[4], qvel[5]
    dx = qvel[0] - c.current[0]
    dy = qvel[1] - c.current[1]
    dz = qvel[2] - c.current[2]
    ur = rot[0] * dx + rot[3] * dy + rot[6] * dz
    vr = rot[1] * dx + rot[4] * dy + rot[7] * dz
    wr = rot[2] * dx + rot[5] * dy + rot[8] * dz
    nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5] = ur, vr, wr, wx, wy, wz
    for i in range(6):
        g[i] = ext[i]
    if c.flow_on:  # Hydrodynamics._flow_velocity
        r = c.flow_point
        fl[0] = ur + (wy * r[2] - wz * r[1])
        fl[1] = vr + (wz * r[0] - wx * r[2])
        fl[2] = wr + (wx * r[1] - wy * r[0])
        fl[3] = math.sqrt(fl[0] * fl[0] + fl[1] * fl[1] + fl[2] * fl[2])
    ma = c.added_mass
    if c.added_mass_on and c.munk_on:
        masked_munk(c, fl, wx, wy, wz, g)
        c0 = wy * wr - wz * vr
        c1 = wz * ur - wx * wr
        c2 = wx * vr - wy * ur
        for i in range(6):
            g[i] += ma[i, 0] * c0 + ma[i, 1] * c1 + ma[i, 2] * c2
    elif c.added_mass_on:
        mom = nu_r[6:12]
        matvec(ma, nu_r, 6, 6, mom)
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
            g[i] += ma[i, 0] * c0 + ma[i, 1] * c1 + ma[i, 2] * c2
    if c.damping_on:
        dl = c.linear_damping
        dq = c.quadratic_damping
        for i in range(6):
            s = 0.0
            for j in range(6):
                s += dl[i, j] * nu_r[j]
            g[i] -= s + dq[i] * abs(nu_r[i]) * nu_r[i]
        if c.speed_damping_on:
            scale = math.exp(-c.speed_damping_decay * fl[3])
            du = c.speed_damping
            for i in range(6):
                s = 0.0
                for j in range(6):
                    s += du[i, j] * nu_r[j]
                g[i] -= scale * s
    fins = c.fins
    for f in range(c.n_fins):
        fin_x = fins[f, 2]
        wf = wr - fin_x * wy
        fz = -(fins[f, 0] * abs(ur) + fins[f, 1] * abs(wf)) * wf
        g[2] += fz
        g[4] -= fin_x * fz
    g[3] -= c.fin_roll_drag * abs(wx) * wx
    if c.n_strips:
        cross_flow_drag(c, vr, wx, wz, g)
    if c.lift_drag_on:
        lift_drag(c, fl, g)
    if c.n_control_fins or c.n_propellers:
        controls(c, fl, act, g)
    if c.buoyancy_on:
        b = c.buoyancy
        bx, by, bz = c.center_of_buoyancy[0], c.center_of_buoyancy[1], c.center_of_buoyancy[2]
        fbx = b * rot[6]
        fby = b * rot[7]
        fbz = b * rot[8]
        g[0] += fbx
        g[1] += fby
        g[2] += fbz
        g[3] += by * fbz - bz * fby
        g[4] += bz * fbx - bx * fbz
        g[5] += bx * fby - by * fbx
    if c.restoring_on:  # waterplane G: heave, roll, pitch from the floating equilibrium
        rest = c.restoring
        ez = -qpos[2]
        ephi = math.atan2(rot[7], rot[8])
        eth = math.asin(min(1.0, max(-1.0, rot[6])))
        for i in range(6):
            g[i] -= rest[i, 0] * ez + rest[i, 1] * ephi + rest[i, 2] * eth
    if c.point_restoring_on:
        point_restoring(c, rot, qpos, g)
    if c.low_speed_on:
        low_speed_terms(c, rot, qvel, ur, vr, wr, g)
    if c.n_loads:
        point_loads(c, rot, g)


@numba.njit(**_JIT)
def cross_flow_drag(c, vr, wx, wz, g):
    """:meth:`Hydrodynamics._add_cross_flow`: the strip-theory cross-flow drag, added to ``g``
    (rows of ``c.cross_flow``: station, coefficient; strips summed in order)."""
    strips = c.cross_flow
    h = c.cross_flow_height
    base = vr - wx * h
    y_sum = 0.0
    n_sum = 0.0
    for i in range(c.n_strips):
        x = strips[i, 0]
        k = strips[i, 1]
        vi = base + wz * x
        f = -k * abs(vi) * vi
        y_sum += f
        n_sum += x * f
    g[1] += y_sum
    g[3] -= h * y_sum
    g[5] += n_sum


@numba.njit(**_JIT)
def masked_munk(c, fl, wx, wy, wz, g):
    """:meth:`Hydrodynamics._add_masked_munk`: ``-(mask o C_A(nu_P)) nu_P`` about the flow
    point, moved to the CG, added to ``g``."""
    ma = c.munk_added_mass
    k = c.munk_mask
    n0, n1, n2, n3, n4, n5 = fl[0], fl[1], fl[2], wx, wy, wz
    p0 = 0.0
    p1 = 0.0
    p2 = 0.0
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    for i in range(6):
        s = 0.0
        s += ma[i, 0] * n0
        s += ma[i, 1] * n1
        s += ma[i, 2] * n2
        s += ma[i, 3] * n3
        s += ma[i, 4] * n4
        s += ma[i, 5] * n5
        if i == 0:
            p0 = s
        elif i == 1:
            p1 = s
        elif i == 2:
            p2 = s
        elif i == 3:
            h0 = s
        elif i == 4:
            h1 = s
        else:
            h2 = s
    f0 = k[0, 4] * p2 * n4 + k[0, 5] * -p1 * n5
    f1 = k[1, 3] * -p2 * n3 + k[1, 5] * p0 * n5
    f2 = k[2, 3] * p1 * n3 + k[2, 4] * -p0 * n4
    f3 = k[3, 1] * p2 * n1 + k[3, 2] * -p1 * n2 + k[3, 4] * h2 * n4 + k[3, 5] * -h1 * n5
    f4 = k[4, 0] * -p2 * n0 + k[4, 2] * p0 * n2 + k[4, 3] * -h2 * n3 + k[4, 5] * h0 * n5
    f5 = k[5, 0] * p1 * n0 + k[5, 1] * -p0 * n1 + k[5, 3] * h1 * n3 + k[5, 4] * -h0 * n4
    r = c.flow_point
    g[0] -= f0
    g[1] -= f1
    g[2] -= f2
    g[3] -= f3 + (r[1] * f2 - r[2] * f1)
    g[4] -= f4 + (r[2] * f0 - r[0] * f2)
    g[5] -= f5 + (r[0] * f1 - r[1] * f0)


@numba.njit(**_JIT)
def lift_drag(c, fl, g):
    """:meth:`Hydrodynamics._add_lift_drag`: the hull's lift and drag with the angle of
    attack at the flow point, added to ``g``."""
    ld = c.lift_drag
    ux, uz, speed = fl[0], fl[2], fl[3]
    alpha = math.atan2(-uz, ux)
    cl = ld[1] * alpha
    cd = ld[2] + ld[3] * cl * cl
    q = ld[0] * speed * speed
    f_lift = q * cl
    f_drag = q * cd
    ca = math.cos(alpha)
    sa = math.sin(alpha)
    fx = ca * -f_drag - sa * -f_lift
    fz = -(sa * -f_drag + ca * -f_lift)
    r = c.flow_point
    g[0] += fx
    g[2] += fz
    g[3] += r[1] * fz
    g[4] += r[2] * fx - r[0] * fz
    g[5] -= r[1] * fx


@numba.njit(**_JIT)
def force_at(g, rx, ry, rz, fx, fy, fz):
    """The reference's ``_add_force_at``: a force at a body point and its moment."""
    g[0] += fx
    g[1] += fy
    g[2] += fz
    g[3] += ry * fz - rz * fy
    g[4] += rz * fx - rx * fz
    g[5] += rx * fy - ry * fx


@numba.njit(**_JIT)
def controls(c, fl, act, g):
    """:meth:`Hydrodynamics._add_controls`: control-fin lift and drag and propeller thrust
    and torque from the actuators' activations, added to ``g``."""
    ux, uy, uz, speed = fl[0], fl[1], fl[2], fl[3]
    fins = c.control_fins
    for f in range(c.n_control_fins):
        delta = act[c.control_fin_act[f]]
        vn = ux * fins[f, 3] + uy * fins[f, 4] + uz * fins[f, 5]
        u2 = ux * ux + vn * vn
        lift = fins[f, 6] * u2 * delta
        drag = fins[f, 7] * u2 * delta * delta
        force_at(
            g,
            fins[f, 0],
            fins[f, 1],
            fins[f, 2],
            lift * fins[f, 3] - drag,
            lift * fins[f, 4],
            lift * fins[f, 5],
        )
    props = c.propellers
    for k in range(c.n_propellers):
        pr = props[k]
        n_s = act[c.propeller_act[k]] / 60.0
        if n_s > 0.0:
            j_term = (pr[11] * speed / pr[6]) * abs(n_s)
            kt = pr[7] * abs(n_s) * n_s + pr[8] * j_term
            kq = pr[9] * abs(n_s) * n_s + pr[10] * j_term
        else:
            kt = pr[7] * abs(n_s) * n_s
            kq = pr[9] * abs(n_s) * n_s
        thrust = pr[12] * (pr[13] * kt)
        torque = pr[15] * (pr[14] * kq)
        force_at(g, pr[0], pr[1], pr[2], thrust * pr[3], thrust * pr[4], thrust * pr[5])
        g[3] += torque * pr[3]
        g[4] += torque * pr[4]
        g[5] += torque * pr[5]


@numba.njit(**_JIT)
def point_loads(c, rot, g):
    """:meth:`Hydrodynamics._add_point_loads`: world-fixed forces at body points, added to
    ``g`` (rows of ``c.loads``: body position, world force)."""
    loads = c.loads
    for k in range(c.n_loads):
        rx, ry, rz = loads[k, 0], loads[k, 1], loads[k, 2]
        f0w, f1w, f2w = loads[k, 3], loads[k, 4], loads[k, 5]
        fx = rot[0] * f0w + rot[3] * f1w + rot[6] * f2w
        fy = rot[1] * f0w + rot[4] * f1w + rot[7] * f2w
        fz = rot[2] * f0w + rot[5] * f1w + rot[8] * f2w
        force_at(g, rx, ry, rz, fx, fy, fz)


@numba.njit(**_JIT)
def point_restoring(c, rot, qpos, g):
    """:meth:`Hydrodynamics._add_point_restoring`: ``-G_P eta_P`` at the restoring point P
    (P's exact heave), as a wrench at the CG, added to ``g``."""
    rest = c.point_restoring
    p = c.restoring_point
    ez = -(qpos[2] + rot[6] * p[0] + rot[7] * p[1] + (rot[8] - 1.0) * p[2])
    ephi = math.atan2(rot[7], rot[8])
    eth = math.asin(min(1.0, max(-1.0, rot[6])))
    for i in range(6):
        g[i] -= rest[i, 0] * ez + rest[i, 1] * ephi + rest[i, 2] * eth


@numba.njit(**_JIT)
def low_speed_terms(c, rot, qvel, ur, vr, wr, g):
    """:meth:`Hydrodynamics._add_low_speed_terms`: ``M_A [w x v; 0] + C_RB(nu) nu`` of the
    linear low-speed model, added to ``g`` (``v`` the absolute body velocity)."""
    wx, wy, wz = qvel[3], qvel[4], qvel[5]
    cur = c.current
    u = ur + (rot[0] * cur[0] + rot[3] * cur[1] + rot[6] * cur[2])
    v = vr + (rot[1] * cur[0] + rot[4] * cur[1] + rot[7] * cur[2])
    w = wr + (rot[2] * cur[0] + rot[5] * cur[1] + rot[8] * cur[2])
    c0 = wy * w - wz * v
    c1 = wz * u - wx * w
    c2 = wx * v - wy * u
    ma = c.added_mass
    for i in range(6):
        g[i] += ma[i, 0] * c0 + ma[i, 1] * c1 + ma[i, 2] * c2
    m = c.rigid_mass
    g[0] += m * c0
    g[1] += m * c1
    g[2] += m * c2
    ig = c.rigid_inertia
    h0 = 0.0
    h0 += ig[0, 0] * wx
    h0 += ig[0, 1] * wy
    h0 += ig[0, 2] * wz
    h1 = 0.0
    h1 += ig[1, 0] * wx
    h1 += ig[1, 1] * wy
    h1 += ig[1, 2] * wz
    h2 = 0.0
    h2 += ig[2, 0] * wx
    h2 += ig[2, 1] * wy
    h2 += ig[2, 2] * wz
    g[3] += wy * h2 - wz * h1
    g[4] += wz * h0 - wx * h2
    g[5] += wx * h1 - wy * h0


@numba.njit(**_JIT)
def rotating_force(c, rot, t, g):
    """:meth:`Hydrodynamics._add_rotating_force`: the world-frame rotating disturbance at time
    ``t``, in the body frame, added to ``g``."""
    d = c.disturbance
    angle = d[1] * t + d[2]
    a_c = d[0] * math.cos(angle)
    a_s = d[0] * math.sin(angle)
    f0 = a_c * d[3] + a_s * d[6]
    f1 = a_c * d[4] + a_s * d[7]
    f2 = a_c * d[5] + a_s * d[8]
    g[0] += rot[0] * f0 + rot[3] * f1 + rot[6] * f2
    g[1] += rot[1] * f0 + rot[4] * f1 + rot[7] * f2
    g[2] += rot[2] * f0 + rot[5] * f1 + rot[8] * f2


@numba.njit(**_JIT)
def added_mass_solve(c, v, rot, g, act, pas, bias, applied, b, a):
    """:meth:`Hydrodynamics.solve`: ``qfrc_applied`` such that MuJoCo's acceleration solves
    ``(M + J^T M_A J) qacc = f`` (``b``, ``a``: scratch of ``nv``)."""
    nv = v.nv
    minv = f64(c.m_total_inv, (nv, nv))
    f0 = act[0] + pas[0] - bias[0]
    f1 = act[1] + pas[1] - bias[1]
    f2 = act[2] + pas[2] - bias[2]
    b[0] = rot[0] * f0 + rot[3] * f1 + rot[6] * f2 + g[0]
    b[1] = rot[1] * f0 + rot[4] * f1 + rot[7] * f2 + g[1]
    b[2] = rot[2] * f0 + rot[5] * f1 + rot[8] * f2 + g[2]
    for i in range(3, 6):
        b[i] = (act[i] + pas[i] - bias[i]) + g[i]
    for i in range(6, nv):
        b[i] = act[i] + pas[i] - bias[i]
    matvec(minv, b, nv, nv, a)
    ma = c.added_mass
    q = b  # reuse: b is not needed any more
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += ma[i, j] * a[j]
        q[i] = g[i] - s
    applied[0] = rot[0] * q[0] + rot[1] * q[1] + rot[2] * q[2]
    applied[1] = rot[3] * q[0] + rot[4] * q[1] + rot[5] * q[2]
    applied[2] = rot[6] * q[0] + rot[7] * q[1] + rot[8] * q[2]
    applied[3] = q[3]
    applied[4] = q[4]
    applied[5] = q[5]
    for i in range(6, nv):
        applied[i] = 0.0


@numba.njit(**_JIT)
def log_row(v, k, qpos, qvel, force, activation):
    r = k.log_rows
    f64(k.log_t, (r + 1,))[r] = k.t
    row_q = f64(k.log_qpos + 8 * v.nq * r, (v.nq,))
    row_v = f64(k.log_qvel + 8 * v.nv * r, (v.nv,))
    row_f = f64(k.log_force + 8 * v.nu * r, (v.nu,))
    row_a = f64(k.log_act + 8 * v.na * r, (v.na,))
    for i in range(v.nq):
        row_q[i] = qpos[i]
    for i in range(v.nv):
        row_v[i] = qvel[i]
    for i in range(v.nu):
        row_f[i] = force[i]
    for i in range(v.na):
        row_a[i] = activation[i]
    k.log_rows = r + 1


def run(coefficients, views, call):
    """``Call.nsteps`` plant steps: [feedback ->] drives -> mj_step1 -> mj_fwdActuation ->
    hydrodynamics -> mj_step2 [-> log row]; stops early on a MuJoCo reset or a non-finite
    feedback command. Returns the steps done."""
    c = carray(coefficients, (1,))[0]
    v = carray(views, (1,))[0]
    k = carray(call, (1,))[0]
    nq, nv, nu = v.nq, v.nv, v.nu
    ctrl = f64(v.ctrl, (nu,))
    qpos = f64(v.qpos, (nq,))
    qvel = f64(v.qvel, (nv,))
    rot = f64(v.hull_xmat, (9,))
    act = f64(v.qfrc_actuator, (nv,))
    pas = f64(v.qfrc_passive, (nv,))
    bias = f64(v.qfrc_bias, (nv,))
    applied = f64(v.qfrc_applied, (nv,))
    force = f64(v.actuator_force, (nu,))
    ext = f64(v.external_wrench, (6,))
    activation = f64(v.act, (v.na + 1,))
    scratch = f64(v.scratch, (28 + 2 * nv,))
    nu_r = scratch[0:12]
    g = scratch[12:18]
    xs = scratch[18:24]
    b = scratch[24 : 24 + nv]
    a = scratch[24 + nv : 24 + 2 * nv]
    fl = scratch[24 + 2 * nv : 28 + 2 * nv]
    warn0 = warnings_count(v)
    done = 0
    k.fb_bad = 0
    for _ in range(k.nsteps):
        if k.fb_on:
            if not feedback(k, ctrl, qpos, qvel, xs):
                k.fb_bad = 1  # a non-finite command ends the run before it is applied
                break
            k.fb_row += 1
        drive_rates(v, k, ctrl, qpos)
        step1(v.model, v.data)
        fwd_actuation(v.model, v.data)
        hydro_wrench(c, rot, qpos, qvel, ext, nu_r, g, activation, fl)
        if c.disturbance_on:
            rotating_force(c, rot, k.t, g)
        added_mass_solve(c, v, rot, g, act, pas, bias, applied, b, a)
        step2(v.model, v.data)
        k.t += k.dt
        done += 1
        if warnings_count(v) != warn0:  # MuJoCo reset the data: stop at the last good row
            break
        if k.log_on:
            k.log_pending += 1
            if k.log_pending == k.log_every:
                log_row(v, k, qpos, qvel, force, activation)
                k.log_pending = 0
    k.done = done
    return done


def build():
    """Compile :func:`run`; returns the numba ``cfunc`` (``.address``, ``._library``)."""
    return numba.cfunc(SIGNATURE, error_model="numpy", fastmath=False)(run)
