"""The plant step loop compiled with numba, calling MuJoCo's C API directly.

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
bindings, loaded process-wide so numba links ``mj_step1`` & co. by symbol name), with the
``mjModel*`` / ``mjData*`` pointers of ``MjModel._address`` / ``MjData._address``; every field
the loop touches (``ctrl``, ``qpos``, ``qvel``, ``xmat``, ``qfrc_*``, ``actuator_force``,
warning counters) is passed as the NumPy view the bindings give, so no struct offsets are hard-
coded. ``d.time`` has no array view: the loop keeps its own copy advanced by ``+= timestep``
after each ``mj_step2``, the same operation MuJoCo's integrator performs (checked against
``d.time`` after every call).

Optionally the loop also evaluates a linear state feedback before every step
(:class:`FeedbackRun`, ``u = sat(-K x)`` on the paper state), so a continuous-time linear
controller such as direct LQR runs with no Python call per physics step.

Limits: a MuJoCo *error* (not a warning) inside the loop would unwind through compiled frames
(none occurs for this model). The machine code is cached on disk by numba (``cache=True``):
~2.5 s to compile in the first process, a fraction of that to load in later ones. This module
imports without numba: :data:`AVAILABLE` is then ``False`` and :class:`CompiledStepper` raises
:class:`ImportError` naming the missing package.
"""

from __future__ import annotations

import glob
import importlib.util
import os

import mujoco
import numpy as np

from odyssey_sim.errors import InputError

#: numba is an optional dependency (``pip install "odyssey-sim[fast]"``), imported on first use
#: only: importing it costs ~0.5 s, which a plain run must not pay.
AVAILABLE = importlib.util.find_spec("numba") is not None

__all__ = [
    "AVAILABLE",
    "CompiledStepper",
    "FeedbackRun",
    "hydro_coefficients",
    "mujoco_library_path",
]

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
    fins = np.array(hydro.fins, dtype=float).reshape(-1, 3)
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
    """The compiled loop (:mod:`odyssey_sim.plant.step_kernel`, imported on first use)."""
    from odyssey_sim.plant import step_kernel

    return step_kernel.run


_KERNEL = None


def loaded() -> bool:
    """Whether this process has already compiled or loaded the loop (no cost to use it)."""
    return _KERNEL is not None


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
        self._no_ids = np.empty(0, dtype=np.int64)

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

    def step(self, nsteps: int = 1, log=None, feedback: FeedbackRun | None = None) -> int:
        """Advance ``nsteps`` physics steps (see :meth:`Simulator.step`); return the steps done.

        With ``feedback`` the loop also evaluates a linear state feedback before every step
        (:class:`FeedbackRun`; the commands are stored in ``feedback.out``). A non-finite
        command stops the loop before that step and sets ``feedback.bad``.
        """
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
        if feedback is None:
            fb = (False, self._empty2, 0.0, self._no_ids, self._empty2, 0)
        else:
            if feedback.row + nsteps > feedback.out.shape[0]:
                raise InputError("the feedback log is too small for this many steps")
            fb = (True, feedback.gain, feedback.limit, feedback.ctrl, feedback.out, feedback.row)
        t0 = float(d.time)
        done, rows, pending, t_end, fb_row, fb_bad = self._run(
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
            *fb,
        )
        if log is not None:
            log.rows, log.pending = int(rows), int(pending)
        if feedback is not None:
            feedback.row, feedback.bad = int(fb_row), bool(fb_bad)
        sim._check_divergence()
        # MuJoCo advances d.time by the same "+= timestep" the loop mirrors
        if done == nsteps and d.time != t_end:
            raise RuntimeError(f"compiled step lost time sync: {d.time!r} vs {t_end!r}")
        return int(done)


class FeedbackRun:
    """A linear state feedback evaluated inside the compiled loop before every physics step.

    ``u = sat(-K x)``, ``x`` the paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` of the
    current MuJoCo state (the formulas of :func:`odyssey_sim.plant.state.paper_state`, same
    operation order), ``sat`` scaling ``u`` to 2-norm ``limit`` when it is larger (``limit``
    ``inf``: none); ``u[i]`` is written to ``ctrl[ctrl_ids[i]]`` and to row ``row`` of
    ``out`` (then ``row += 1``). It is the compiled twin of
    :meth:`odyssey_sim.interfaces.LinearFeedback.evaluate` (bitwise equal, tested).
    """

    def __init__(self, gain: np.ndarray, limit: float, ctrl_ids, capacity: int) -> None:
        self.gain = np.ascontiguousarray(gain, dtype=float)
        if self.gain.ndim != 2 or self.gain.shape[1] != 6:
            raise InputError(f"feedback gain must be (r, 6), got shape {self.gain.shape}")
        self.limit = float(limit)
        self.ctrl = np.asarray(ctrl_ids, dtype=np.int64)
        if self.ctrl.shape != (self.gain.shape[0],):
            raise InputError("feedback needs one actuator index per gain row")
        self.out = np.zeros((int(capacity), self.gain.shape[0]))
        self.row = 0
        self.bad = False
