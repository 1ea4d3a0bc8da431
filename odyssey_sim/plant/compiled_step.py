"""The plant step loop compiled with numba, calling MuJoCo's C API directly (the default path).

One call runs ``K`` physics steps of exactly the loop of
:meth:`odyssey_sim.plant.simulator.Simulator.step`::

    drive rate commands (slew clip)  ->  mj_step1  ->  mj_fwdActuation
        ->  hydrodynamic generalized force into qfrc_applied  ->  mj_step2  [-> log row]

with the same floating-point operations in the same order as the NumPy reference
(:meth:`Drive.rate` of every unit, :meth:`Hydrodynamics.wrench` and :meth:`Hydrodynamics.solve`),
so the trajectory is the same bit for bit (``tests/test_compiled_step.py``). The numba source is
:mod:`odyssey_sim.plant.step_kernel`, split into one helper per piece of the reference; it takes
the vehicle's coefficients as one structure (:data:`COEFFICIENTS`, a NumPy record), where the
MuJoCo fields live (:data:`VIEWS`) and this call's inputs and outputs (:data:`CALL`).

MuJoCo is reached through the wheel's own shared library (``libmujoco.so.*`` next to the
bindings, loaded process-wide so the loop links ``mj_step1`` & co. by symbol name), with the
``mjModel*`` / ``mjData*`` pointers of ``MjModel._address`` / ``MjData._address``; every field
the loop touches is addressed through the NumPy view the bindings give, so no struct offsets
are hard-coded. ``d.time`` has no array view: the loop keeps its own copy advanced by ``+=
timestep`` after each ``mj_step2``, the same operation MuJoCo's integrator performs (checked
against ``d.time`` after every call).

Optionally the loop also evaluates a linear state feedback before every step
(:class:`FeedbackRun`, ``u = sat(-K x)`` on the paper state), so a continuous-time linear
controller such as direct LQR runs with no Python call per physics step.

Loading (why a run pays almost nothing for the compiled loop)
-------------------------------------------------------------
numba's own cache loads through numba's dispatcher: importing numba (~0.2 s) and building its
typing and target registries on the first call (~0.3 s) cost a process ~0.5 s before the first
step, which made a process's first compiled run 2-8x slower than the next ones. Here the loop is
compiled once as a C function (``numba.cfunc``) and its machine code (an object file) is cached
by this module; a later process maps it with llvmlite alone and calls it through :mod:`ctypes`
(~5 ms, no numba import). The cache file is checked (a SHA-256 of its code, and a key of the
kernel source, record layouts, numba/llvmlite/Python versions and host CPU) before use: a
corrupt, stale, unreadable or unwritable cache means a recompile (one warning line when the
result cannot be saved), and when the loop cannot be compiled at all the simulator steps with
the NumPy reference instead (one warning line). Cache folder: ``$NUMBA_CACHE_DIR/odyssey_sim``
when that variable is set, else ``__pycache__`` next to this module, else the user's cache
folder.

Limits: a MuJoCo *error* (not a warning) inside the loop would unwind through compiled frames
(none occurs for this model). The loop holds the GIL while it runs.
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import importlib.metadata
import importlib.util
import json
import logging
import os
import platform
import sys
import tempfile
import threading

import mujoco
import numpy as np

from odyssey_sim.errors import InputError

#: Whether the compiled loop can be used: numba (a core dependency) is installed. A process
#: pays for it only when a compiled simulator is built (~5 ms from the cache).
AVAILABLE = importlib.util.find_spec("numba") is not None

__all__ = [
    "AVAILABLE",
    "CALL",
    "COEFFICIENTS",
    "CompiledStepper",
    "FeedbackRun",
    "KernelUnavailable",
    "VIEWS",
    "coefficients",
    "load_kernel",
    "loaded",
    "mujoco_library_path",
]

_LOG = logging.getLogger(__name__)

#: Warnings that mean a blow-up (MuJoCo resets the data on them); same set as the simulator.
_BAD_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
)
#: Most fin pairs a hull may have in the compiled loop's coefficient record.
MAX_FINS = 8
#: Most world-fixed point loads a hull may have in the record.
MAX_LOADS = 4
#: Most cross-flow strips (Hull.cross_flow) a hull may have in the record.
MAX_STRIPS = 64
#: Most control fins and most propellers a vehicle may have in the record.
MAX_CONTROL_FINS = 8
MAX_PROPELLERS = 4

_f8, _i8 = np.float64, np.int64
#: The vehicle's hydrodynamic coefficients, MuJoCo body frame (one record per simulator).
COEFFICIENTS = np.dtype(
    [
        ("added_mass", _f8, (6, 6)),  # M_A (zeros with added mass off)
        ("linear_damping", _f8, (6, 6)),
        ("quadratic_damping", _f8, (6,)),
        ("restoring", _f8, (6, 3)),  # columns (Z, phi, theta) of FLIP6 G (surface vessel)
        ("fins", _f8, (MAX_FINS, 3)),  # (1/2 rho S C_La, 1/2 rho S C_D, x_f) per fin pair
        ("center_of_buoyancy", _f8, (3,)),
        ("current", _f8, (3,)),  # world frame
        ("buoyancy", _f8),
        ("fin_roll_drag", _f8),  # sum of the fin pairs' roll drag k on |p| p
        ("m_total_inv", _i8),  # address of the (nv, nv) inverse of M_b + M_A
        ("n_fins", _i8),
        ("added_mass_on", _i8),
        ("damping_on", _i8),
        ("buoyancy_on", _i8),
        ("restoring_on", _i8),
        # rotating disturbance (RotatingForce): magnitude, rate, phase, e1 (3), e2 (3), world
        ("disturbance", _f8, (9,)),
        ("disturbance_on", _i8),
        # restoring about a point P (Hull.restoring_point): columns moved to the CG, P
        ("point_restoring", _f8, (6, 3)),
        ("restoring_point", _f8, (3,)),
        ("point_restoring_on", _i8),
        # linear low-speed model (Hull.coriolis False): composite m and I_g (MuJoCo frame)
        ("rigid_mass", _f8),
        ("rigid_inertia", _f8, (3, 3)),
        ("low_speed_on", _i8),
        # world-fixed point loads (Hull.loads): body position (3), world force (3) per row
        ("loads", _f8, (MAX_LOADS, 6)),
        ("n_loads", _i8),
        # strip-theory cross-flow drag (Hull.cross_flow): (x_i, k_i) per strip, line height
        ("cross_flow", _f8, (MAX_STRIPS, 2)),
        ("cross_flow_height", _f8),
        ("n_strips", _i8),
        # flow-dependent terms at the flow point P (Hull.flow_point, MuJoCo frame)
        ("flow_point", _f8, (3,)),
        ("flow_on", _i8),
        ("speed_damping", _f8, (6, 6)),  # D_U of exp(-k U) D_U nu_r
        ("speed_damping_decay", _f8),
        ("speed_damping_on", _i8),
        ("lift_drag", _f8, (4,)),  # 1/2 rho S, C_L_alpha, C_D0, k_induced
        ("lift_drag_on", _i8),
        ("munk_added_mass", _f8, (6, 6)),  # M_A about P
        ("munk_mask", _f8, (6, 6)),
        ("munk_on", _i8),
        # control fins: r (3), n (3), 1/2 rho S C_Ld, 1/2 rho S C_D; activation addresses
        ("control_fins", _f8, (MAX_CONTROL_FINS, 8)),
        ("control_fin_act", _i8, (MAX_CONTROL_FINS,)),
        ("n_control_fins", _i8),
        # propellers: r (3), d (3), D, K_T0, dK_T/dJ, K_Q0, dK_Q/dJ, 1 - w, 1 - t, rho D^4,
        # rho D^5, torque factor; activation addresses
        ("propellers", _f8, (MAX_PROPELLERS, 16)),
        ("propeller_act", _i8, (MAX_PROPELLERS,)),
        ("n_propellers", _i8),
    ],
    align=True,
)
#: Addresses of the MuJoCo fields (and drive indices) the loop touches (one per simulator).
VIEWS = np.dtype(
    [
        (name, _i8)
        for name in (
            "model",
            "data",
            "ctrl",
            "qpos",
            "qvel",
            "hull_xmat",
            "qfrc_actuator",
            "qfrc_passive",
            "qfrc_bias",
            "qfrc_applied",
            "actuator_force",
            "act",
            "external_wrench",
            "scratch",
            "drives",
            "hinges",
            "nq",
            "nv",
            "nu",
            "na",
            "n_units",
        )
    ]
    + [("warnings", _i8, (3,))],
    align=True,
)
#: One call: inputs (steps, time, drive commands, log and feedback buffers) and results.
CALL = np.dtype(
    [
        ("nsteps", _i8),
        ("t", _f8),
        ("dt", _f8),
        ("servo_mode", _i8),
        ("servo_par", _i8),
        ("log_on", _i8),
        ("log_every", _i8),
        ("log_rows", _i8),
        ("log_pending", _i8),
        ("log_t", _i8),
        ("log_qpos", _i8),
        ("log_qvel", _i8),
        ("log_force", _i8),
        ("log_act", _i8),
        ("fb_on", _i8),
        ("fb_rows", _i8),
        ("fb_gain", _i8),
        ("fb_limit", _f8),
        ("fb_ctrl", _i8),
        ("fb_out", _i8),
        ("fb_row", _i8),
        ("fb_bad", _i8),
        ("done", _i8),
    ],
    align=True,
)


class KernelUnavailable(RuntimeError):
    """The compiled loop could neither be loaded from the cache nor compiled."""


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


def _address(array: np.ndarray) -> int:
    if not (array.flags.c_contiguous or array.ndim == 0):
        raise ValueError("the compiled loop needs C-contiguous arrays")
    return int(array.ctypes.data)


def coefficients(hydro) -> np.ndarray:
    """The :data:`COEFFICIENTS` record of a :class:`~odyssey_sim.plant.hydrodynamics.Hydrodynamics`
    (a 1-element array; it refers to ``hydro.m_total_inv``, which must stay alive)."""
    sw = hydro.switches
    if len(hydro.fins) > MAX_FINS:
        raise KernelUnavailable(f"the compiled loop takes at most {MAX_FINS} fin pairs")
    rec = np.zeros(1, dtype=COEFFICIENTS)
    r = rec[0]
    r["added_mass"] = hydro.m_added
    r["linear_damping"] = hydro.d_linear
    r["quadratic_damping"] = hydro.d_quadratic
    restoring = sw.buoyancy and hydro.restoring_mj is not None
    if restoring:
        r["restoring"] = hydro.restoring_mj
    for k, fin in enumerate(hydro.fins):
        r["fins"][k] = fin
    r["n_fins"] = len(hydro.fins)
    r["center_of_buoyancy"] = hydro.cb_mj
    r["current"] = hydro.current_world_mj
    r["buoyancy"] = hydro.buoyancy_force
    r["fin_roll_drag"] = hydro.fin_roll_drag
    r["m_total_inv"] = _address(hydro.m_total_inv)
    r["added_mass_on"] = sw.added_mass and hydro.coriolis  # C_A: off in the low-speed model
    r["damping_on"] = sw.damping
    r["buoyancy_on"] = sw.buoyancy
    r["restoring_on"] = restoring
    dist = hydro.disturbance
    if dist is not None:
        e1, e2 = dist.axes_mj()
        r["disturbance"] = (dist.magnitude, dist.rate, dist.phase, *e1, *e2)
        r["disturbance_on"] = 1
    if sw.buoyancy and hydro.point_restoring is not None:
        r["point_restoring"], r["restoring_point"] = hydro.point_restoring
        r["point_restoring_on"] = 1
    if not hydro.coriolis:
        r["rigid_mass"], r["rigid_inertia"] = hydro.rigid_mass, hydro.rigid_inertia_mj
        r["low_speed_on"] = 1
    if len(hydro.loads) > MAX_LOADS:
        raise KernelUnavailable(f"the compiled loop takes at most {MAX_LOADS} point loads")
    for k, (pos, force) in enumerate(hydro.loads):
        r["loads"][k] = (*pos, *force)
    r["n_loads"] = len(hydro.loads)
    if len(hydro.cross_flow) > MAX_STRIPS:
        raise KernelUnavailable(f"the compiled loop takes at most {MAX_STRIPS} cross-flow strips")
    for k, strip in enumerate(hydro.cross_flow):
        r["cross_flow"][k] = strip
    r["cross_flow_height"] = hydro.cross_flow_height
    r["n_strips"] = len(hydro.cross_flow)
    r["flow_point"] = hydro.flow_point_mj
    r["flow_on"] = hydro.flow_terms
    if hydro.speed_damping is not None:
        r["speed_damping"] = hydro.speed_damping
        r["speed_damping_decay"] = hydro.speed_damping_decay
        r["speed_damping_on"] = 1
    if hydro.lift_drag is not None:
        r["lift_drag"] = hydro.lift_drag
        r["lift_drag_on"] = 1
    if hydro.munk is not None:
        r["munk_added_mass"], r["munk_mask"] = hydro.munk
        r["munk_on"] = 1
    if len(hydro.control_fins) > MAX_CONTROL_FINS or len(hydro.propellers) > MAX_PROPELLERS:
        raise KernelUnavailable(
            f"the compiled loop takes at most {MAX_CONTROL_FINS} control fins and "
            f"{MAX_PROPELLERS} propellers"
        )
    for k, (adr, pos, axis, lift, drag) in enumerate(hydro.control_fins):
        r["control_fins"][k] = (*pos, *axis, lift, drag)
        r["control_fin_act"][k] = adr
    r["n_control_fins"] = len(hydro.control_fins)
    for k, (adr, pos, axis, numbers) in enumerate(hydro.propellers):
        r["propellers"][k] = (*pos, *axis, *numbers)
        r["propeller_act"][k] = adr
    r["n_propellers"] = len(hydro.propellers)
    return rec


# ---- loading: machine code from our cache, else compiled once by numba ------------------------
_KERNEL = None  # the ctypes function, once loaded
_ENGINE = None  # keeps the mapped machine code alive
_WARNED = False
_LOAD_LOCK = threading.Lock()  # one load per process, also with threaded workers
_CFUNC = ctypes.PYFUNCTYPE(ctypes.c_int64, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
_MAGIC = b"odyssey-sim step kernel 1\n"


def _warn_once(message: str) -> None:
    global _WARNED
    if not _WARNED:
        _WARNED = True
        _LOG.warning("odyssey-sim: %s", message)


def loaded() -> bool:
    """Whether this process has already loaded the loop (no cost to use it)."""
    return _KERNEL is not None


def _kernel_source() -> bytes:
    spec = importlib.util.find_spec("odyssey_sim.plant.step_kernel")
    with open(spec.origin, "rb") as fh:
        return fh.read()


def _cache_key(llvm) -> str:
    parts = [
        _kernel_source(),
        repr((COEFFICIENTS.descr, VIEWS.descr, CALL.descr)).encode(),
        importlib.metadata.version("numba").encode(),
        importlib.metadata.version("llvmlite").encode(),
        sys.version.encode(),
        platform.machine().encode(),
        llvm.get_host_cpu_name().encode(),
        llvm.get_host_cpu_features().flatten().encode(),
        os.path.basename(mujoco_library_path()).encode(),
    ]
    return hashlib.sha256(b"\0".join(parts)).hexdigest()


def _cache_dirs() -> list[str]:
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return [os.path.join(env, "odyssey_sim")]
    user = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return [
        os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__"),
        os.path.join(user, "odyssey-sim"),
    ]


def _read_cache(path: str, key: str) -> tuple[str, bytes] | None:
    """``(symbol, object code)`` of a valid cache file, else None (missing, corrupt, stale)."""
    try:
        with open(path, "rb") as fh:
            blob = fh.read()
        if not blob.startswith(_MAGIC):
            return None
        header, _, code = blob[len(_MAGIC) :].partition(b"\n")
        meta = json.loads(header)
        if meta.get("key") != key or meta.get("sha256") != hashlib.sha256(code).hexdigest():
            return None
        return str(meta["symbol"]), code
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _write_cache(folder: str, name: str, key: str, symbol: str, code: bytes) -> None:
    """Write atomically (temp file + rename); raises OSError when the folder refuses it."""
    os.makedirs(folder, exist_ok=True)
    header = json.dumps({"key": key, "symbol": symbol, "sha256": hashlib.sha256(code).hexdigest()})
    fd, tmp = tempfile.mkstemp(prefix=".step_kernel-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(_MAGIC + header.encode() + b"\n" + code)
        os.chmod(tmp, 0o644)  # readable like the bytecode next to it (mkstemp makes 0600)
        os.replace(tmp, os.path.join(folder, name))
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _stand_ins() -> dict[str, object]:
    """Symbols numba's C-function wrapper refers to on paths the loop never takes (error
    reporting, reference counts of NumPy-owned arrays). The loop runs with the GIL held, so
    acquiring it is a no-op; numba, when imported, registers its own (equivalent) ones."""
    noop = ctypes.CFUNCTYPE(None, ctypes.c_void_p)(lambda _p: None)
    names = ("numba_gil_ensure", "numba_gil_release", "NRT_MemInfo_call_dtor")
    return {name: noop for name in names}


_KEEP: list[object] = []  # ctypes callbacks registered with LLVM stay alive


def _map_object(llvm, symbol: str, code: bytes):
    """Map cached machine code into the process with llvmlite; returns the ctypes function."""
    global _ENGINE
    for name, fn in _stand_ins().items():
        if not llvm.address_of_symbol(name):
            _KEEP.append(fn)
            llvm.add_symbol(name, ctypes.cast(fn, ctypes.c_void_p).value)
    tm = llvm.Target.from_default_triple().create_target_machine()
    engine = llvm.create_mcjit_compiler(llvm.parse_assembly(""), tm)
    engine.add_object_file(llvm.ObjectFileRef.from_data(code))
    engine.finalize_object()
    address = engine.get_function_address(symbol)
    if not address:
        raise KernelUnavailable(f"cached step loop has no symbol {symbol}")
    _ENGINE = engine
    return _CFUNC(address)


def _compile(llvm) -> tuple[str, bytes | None, object]:
    """Compile with numba: ``(symbol, object code or None, ctypes function)``."""
    try:
        from odyssey_sim.plant import step_kernel

        cf = step_kernel.build()
    except Exception as exc:  # numba missing, or a compile error
        raise KernelUnavailable(f"cannot compile the step loop ({exc})") from exc
    _KEEP.append(cf)
    try:  # numba's own target machine and final module: the code numba just mapped
        lib = cf._library
        code = bytes(lib._codegen._tm.emit_object(lib._final_module))
    except Exception:  # a numba without these internals: usable, not cacheable
        code = None
    return cf.native_name, code, _CFUNC(cf.address)


def load_kernel():
    """The compiled loop as a ctypes function ``run(Coefficients*, Views*, Call*) -> steps``:
    mapped from the cache, else compiled (and cached). Raises :class:`KernelUnavailable`."""
    if _KERNEL is not None:
        return _KERNEL
    with _LOAD_LOCK:
        return _load_kernel()


def _load_kernel():
    global _KERNEL
    if _KERNEL is not None:
        return _KERNEL
    if not AVAILABLE:
        raise KernelUnavailable("the compiled step loop needs numba (pip install 'numba>=0.68')")
    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    llvm.load_library_permanently(mujoco_library_path())
    key = _cache_key(llvm)
    name = f"step_kernel-{key[:24]}.bin"
    folders = _cache_dirs()
    for folder in folders:
        found = _read_cache(os.path.join(folder, name), key)
        if found is not None:
            try:
                _KERNEL = _map_object(llvm, *found)
                return _KERNEL
            except Exception:  # unusable despite its checksum: recompile
                pass
    symbol, code, fn = _compile(llvm)
    if code is None:
        _warn_once("the compiled step loop cannot be cached with this numba; compiled per process")
    else:
        errors = []
        for folder in folders:
            try:
                _write_cache(folder, name, key, symbol, code)
                break
            except OSError as exc:
                errors.append(f"{folder}: {exc.strerror or exc}")
        else:
            _warn_once(
                "cannot save the compiled step loop (" + "; ".join(errors) + "); it is "
                "compiled again in every process"
            )
    _KERNEL = fn
    return _KERNEL


def note_fallback(reason: Exception) -> None:
    """One warning line: the simulator steps with the NumPy reference (same run, slower)."""
    _warn_once(f"{reason}; stepping with the NumPy reference instead (same results, slower)")


class CompiledStepper:
    """Run :meth:`Simulator.step` 's loop compiled, on an existing :class:`Simulator`.

    It reads the simulator's current command (servo reference, rate, command time) and
    hydrodynamic coefficients at each :meth:`step` call, so it can be interleaved with
    ``sim.apply_command``, ``sim.set_body_wrench`` and ``sim.reset``. Same signature and
    divergence behaviour as ``Simulator.step``. Raises :class:`KernelUnavailable` when the loop
    can be neither loaded nor compiled.
    """

    def __init__(self, sim) -> None:
        self.sim = sim
        self._run = load_kernel()
        m, d = sim.model, sim.data
        hydro = sim.hydro
        self._coef = coefficients(hydro)
        self._hydro = hydro  # owns m_total_inv and external_wrench, addressed by the records
        self._scratch = np.zeros(28 + 2 * m.nv)
        self._drives = np.array([u.drive_id for u in sim.units], dtype=np.int64)
        self._hinges = np.array([u.qpos for u in sim.units], dtype=np.int64)
        self._mode = np.zeros(len(sim.units), dtype=np.int64)
        self._par = np.zeros((len(sim.units), 5))
        self._xmat = d.xmat  # (nbody, 9) view
        self._warn = d.warning.number  # strided int32 view of the warning counters
        views = np.zeros(1, dtype=VIEWS)
        v = views[0]
        v["model"], v["data"] = int(m._address), int(d._address)
        for field in ("ctrl", "qpos", "qvel", "qfrc_actuator", "qfrc_passive", "qfrc_bias"):
            v[field] = _address(getattr(d, field))
        v["qfrc_applied"] = _address(d.qfrc_applied)
        v["actuator_force"] = _address(d.actuator_force)
        # the activations (+1: a valid view when the model has none)
        self._act = d.act if d.act.size else np.zeros(1)
        v["act"] = _address(self._act)
        v["hull_xmat"] = _address(d.xmat[hydro.hull_id])
        v["external_wrench"] = _address(hydro.external_wrench)
        v["scratch"] = _address(self._scratch)
        v["drives"], v["hinges"] = _address(self._drives), _address(self._hinges)
        v["nq"], v["nv"], v["nu"], v["n_units"] = m.nq, m.nv, m.nu, len(sim.units)
        v["na"] = m.na
        base = int(self._warn.ctypes.data)
        stride = int(self._warn.strides[0])
        v["warnings"] = [base + stride * w for w in _BAD_WARNINGS]
        self._views = views
        self._call = np.zeros(1, dtype=CALL)
        self._empty = np.zeros((1, 1))
        self._no_ids = np.zeros(1, dtype=np.int64)

    def _servo(self) -> None:
        """Per unit: the drive's mode (0 rate, 1 angle ramp) and its parameters."""
        for k, u in enumerate(self.sim.units):
            dr = u.drive
            self._mode[k] = int(dr.angle_ref is not None)
            self._par[k] = (
                0.0 if dr.angle_ref is None else dr.angle_ref,
                dr.rate_ref,
                dr.t_cmd,
                dr.kp,
                dr.limit,
            )

    def step(self, nsteps: int = 1, log=None, feedback: FeedbackRun | None = None) -> int:
        """Advance ``nsteps`` physics steps (see :meth:`Simulator.step`); return the steps done.

        With ``feedback`` the loop also evaluates a linear state feedback before every step
        (:class:`FeedbackRun`; the commands are stored in ``feedback.out``). A non-finite
        command stops the loop before that step and sets ``feedback.bad``.
        """
        if isinstance(nsteps, bool) or not isinstance(nsteps, (int, np.integer)) or nsteps < 0:
            raise InputError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        sim = self.sim
        d = sim.data
        self._servo()
        call = self._call
        k = call[0]
        k["nsteps"], k["t"], k["dt"] = int(nsteps), float(d.time), sim.dt
        k["servo_mode"], k["servo_par"] = _address(self._mode), _address(self._par)
        if log is None:
            k["log_on"], k["log_every"], k["log_rows"], k["log_pending"] = 0, 1, 0, 0
        else:
            if log.rows + (log.pending + nsteps) // log.every > log.t.shape[0]:
                raise InputError("the step log is too small for this many steps")
            k["log_on"], k["log_every"] = 1, log.every
            k["log_rows"], k["log_pending"] = log.rows, log.pending
            k["log_t"], k["log_qpos"] = _address(log.t), _address(log.qpos)
            k["log_qvel"], k["log_force"] = _address(log.qvel), _address(log.force)
            k["log_act"] = _address(log.act)
        if feedback is None:
            k["fb_on"] = 0
        else:
            if feedback.row + nsteps > feedback.out.shape[0]:
                raise InputError("the feedback log is too small for this many steps")
            k["fb_on"], k["fb_rows"] = 1, feedback.gain.shape[0]
            k["fb_gain"], k["fb_limit"] = _address(feedback.gain), feedback.limit
            k["fb_ctrl"], k["fb_out"] = _address(feedback.ctrl), _address(feedback.out)
            k["fb_row"] = feedback.row
        done = int(self._run(self._coef.ctypes.data, self._views.ctypes.data, call.ctypes.data))
        if log is not None:
            log.rows, log.pending = int(k["log_rows"]), int(k["log_pending"])
        if feedback is not None:
            feedback.row, feedback.bad = int(k["fb_row"]), bool(k["fb_bad"])
        sim._check_divergence()
        # MuJoCo advances d.time by the same "+= timestep" the loop mirrors
        t_end = float(k["t"])
        if done == nsteps and d.time != t_end:
            raise RuntimeError(f"compiled step lost time sync: {d.time!r} vs {t_end!r}")
        return done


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
        self.ctrl = np.ascontiguousarray(ctrl_ids, dtype=np.int64)
        if self.ctrl.shape != (self.gain.shape[0],):
            raise InputError("feedback needs one actuator index per gain row")
        self.out = np.zeros((int(capacity), self.gain.shape[0]))
        self.row = 0
        self.bad = False
