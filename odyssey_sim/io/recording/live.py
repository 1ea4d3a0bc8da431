"""Live streaming: send a run to a Rerun viewer or server while it is being simulated.

:class:`LiveStream` is an observer for :func:`odyssey_sim.closed_loop.runner.run_closed_loop`
(``observer=stream``): the runner calls it every ``observe_every`` simulated seconds with the
rows logged since the previous call, and it sends them at once as columns through the same
:class:`~odyssey_sim.io.recording.writer.RecordingWriter` as the ``.rrd`` file — same
entities, same blueprint; :meth:`LiveStream.finish` adds the set-points, the trail and the
properties (metrics included) after the run.

Two ways to reach a viewer (Rerun 0.41):

* ``connect=URL`` — ``RecordingStream.connect_grpc``: stream to a running viewer or server
  (``rerun`` with no arguments starts one); ``URL`` is ``rerun[+http|+https]://HOST:PORT/proxy``,
  default :data:`DEFAULT_CONNECT_URL`. The port is checked to accept connections first, so a
  missing viewer is a clear error rather than ten silent seconds of retries.
* ``serve=True`` — a gRPC server in this process (``rr.GrpcServerSink``) on ``127.0.0.1:port``
  (loopback only: nothing is exposed beyond this machine); a viewer connects with
  ``rerun --connect URL`` (:meth:`LiveStream.watch_command`). Not ``rerun URL``: a viewer
  started that way first opens its own server on the default port 9876, which is the port
  served here by default, and then shows nothing; with ``--connect`` it takes a free port for
  its own server (``rerun --help``, rerun-sdk 0.41). The server buffers everything sent (up to
  ``server_memory_limit``), so a viewer that connects late still gets the whole run. It stops
  when the stream is closed.

A run's values do not depend on streaming: the runner steps the same schedule in blocks.
"""

from __future__ import annotations

import re
import socket
import uuid
from collections.abc import Mapping

import rerun as rr

from odyssey_sim import validation
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.errors import InputError
from odyssey_sim.io.recording import scene, series
from odyssey_sim.io.recording.properties import property_groups
from odyssey_sim.io.recording.writer import RecordingWriter
from odyssey_sim.plant.simulator import load_model
from odyssey_sim.vehicles.spec import VehicleSpec

__all__ = ["DEFAULT_CONNECT_URL", "DEFAULT_SERVE_PORT", "LiveStream", "check_connect_url"]

#: Rerun's default viewer address (``rerun`` with no arguments listens there).
DEFAULT_CONNECT_URL = "rerun+http://127.0.0.1:9876/proxy"
#: Rerun's default gRPC port.
DEFAULT_SERVE_PORT = 9876
_URL = re.compile(r"^rerun(\+https?)?://(?P<host>\[[^\]]+\]|[^/:\s]+)(:(?P<port>\d+))?/proxy$")


def check_connect_url(url: str, *, probe: bool = True, timeout_s: float = 2.0) -> str:
    """``url`` if it is a Rerun gRPC proxy URL and (``probe``) its port accepts a TCP
    connection; :class:`InputError` (parameter ``connect``) otherwise."""
    match = _URL.match(url) if isinstance(url, str) else None
    if match is None:
        raise InputError(
            f"connect URL must look like {DEFAULT_CONNECT_URL} (scheme rerun://, rerun+http:// "
            f"or rerun+https://, path /proxy), got {url!r}",
            "connect",
        )
    if probe:
        host = match["host"].strip("[]")
        default = 443 if url.startswith("rerun+https") else DEFAULT_SERVE_PORT
        port = int(match["port"]) if match["port"] else default
        try:
            with socket.create_connection((host, port), timeout=timeout_s):
                pass
        except OSError as exc:
            raise InputError(
                f"connect: no Rerun viewer or server answers at {url} ({exc.strerror or exc}); "
                "start one with `rerun` first",
                "connect",
            ) from None
    return url


def check_serve_port(port: int) -> int:
    """``port`` if a server can listen on ``127.0.0.1:port`` now; :class:`InputError`
    (parameter ``serve_port``) otherwise."""
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise InputError(f"serve_port must be an integer in [1, 65535], got {port!r}", "serve_port")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError as exc:
            raise InputError(
                f"serve_port {port} cannot be used ({exc.strerror or exc}); choose another",
                "serve_port",
            ) from None
    return port


class LiveStream:
    """Stream one run of ``vehicle`` to Rerun as it is simulated (see the module docstring).

    Parameters
    ----------
    vehicle : the plant's description (the scene is generated from its model).
    ideal_wrench : the plant has the ideal-wrench actuators (the controller uses them).
    connect : stream to this viewer/server URL, or
    serve : serve the stream from this process on ``127.0.0.1:serve_port``.
    application_id, max_rate_hz : as for :func:`~odyssey_sim.io.recording.save_recording`.

    ``stream(block)`` sends a block of rows; :meth:`finish` the end of the run; :meth:`close`
    flushes and disconnects (and stops a served stream). Use it as a context manager.
    """

    def __init__(
        self,
        vehicle: VehicleSpec,
        *,
        ideal_wrench: bool = False,
        connect: str | None = None,
        serve: bool = False,
        serve_port: int = DEFAULT_SERVE_PORT,
        application_id: str = "odyssey-sim",
        max_rate_hz: float | None = series.DEFAULT_MAX_RATE_HZ,
        server_memory_limit: str = "1GiB",
    ) -> None:
        if not isinstance(vehicle, VehicleSpec):
            raise InputError(
                f"vehicle must be an odyssey_sim.vehicles.spec.VehicleSpec, got {vehicle!r}",
                "vehicle",
            )
        validation.boolean(ideal_wrench, "ideal_wrench")
        validation.boolean(serve, "serve")
        if connect is not None and not isinstance(connect, str):
            raise InputError(f"connect must be a URL or None, got {connect!r}", "connect")
        if not isinstance(application_id, str) or not application_id:
            raise InputError(
                f"application_id must be a non-empty string, got {application_id!r}",
                "application_id",
            )
        if max_rate_hz is not None:
            validation.positive_number(max_rate_hz, "max_rate_hz")
        if (connect is None) == (not serve):
            raise InputError("give exactly one of connect=URL and serve=True", "connect")
        self.served = serve
        model = load_model(vehicle, ideal_wrench=ideal_wrench)
        units = tuple(u.name for u in vehicle.azimuth_units)
        thrusters = tuple(t.name for t in vehicle.all_thrusters)
        blueprint = series.recording_blueprint(
            vehicle.name, units, tuple(a.name for a in vehicle.controls)
        )
        self.application_id = application_id
        self.rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        controls = tuple(a.name for a in vehicle.controls)
        self.writer = RecordingWriter(
            self.rec, model, units, thrusters, tuple(vehicle.held_dofs), max_rate_hz, controls
        )
        if connect is not None:
            self.url = check_connect_url(connect)
            self.rec.connect_grpc(self.url, default_blueprint=blueprint)
        else:
            port = check_serve_port(serve_port)
            sink = rr.GrpcServerSink(
                bind_ip="127.0.0.1", port=port, server_memory_limit=server_memory_limit
            )
            self.rec.set_sinks(sink, default_blueprint=blueprint)
            self.url = f"rerun+http://127.0.0.1:{port}/proxy"
        self.writer.begin()
        self.blocks = 0

    def watch_command(self) -> str:
        """The shell command that shows this stream: for a served stream a viewer that connects
        to it (``rerun --connect URL``: its own server then takes a free port instead of the
        9876 this one may hold); for ``connect`` the viewer is already there (``rerun``)."""
        return f"rerun --connect {self.url}" if self.served else "rerun"

    def __call__(self, block: Trajectory) -> None:
        """Send a block of rows (the runner's observer call)."""
        if not isinstance(block, Trajectory):
            raise InputError(f"block must be a Trajectory, got {type(block).__name__}", "block")
        self.writer.rows(block)
        self.blocks += 1

    def finish(self, traj: Trajectory, properties: Mapping[str, object] | None = None) -> None:
        """After the run: set-points, the CG trail and the properties of the whole ``traj``."""
        if not isinstance(traj, Trajectory):
            raise InputError(f"traj must be a Trajectory, got {type(traj).__name__}", "traj")
        if properties is not None and not isinstance(properties, Mapping):
            raise InputError(
                f"properties must be a mapping or None, got {type(properties).__name__}",
                "properties",
            )
        groups = property_groups(
            traj,
            properties,
            application_id=self.application_id,
            arrow_scale=scene.ARROW_SCALE,
            timeline=series.TIMELINE,
        )
        groups["run"]["live_blocks"] = self.blocks
        self.writer.end(traj.pos_mj, groups)
        self.rec.flush(timeout_sec=10.0)

    def close(self) -> None:
        """Flush what is pending and disconnect (a served stream's server stops)."""
        try:
            self.rec.flush(timeout_sec=10.0)
        finally:
            self.rec.disconnect()

    def __enter__(self) -> LiveStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
