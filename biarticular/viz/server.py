"""The meshcat server: a subprocess owned by this process, and a client that times out.

``MeshcatServer`` starts meshcat's own server (``ZMQWebSocketBridge``) with a
timeout and a clear error when a port is taken; ``_connect`` attaches a
``meshcat.Visualizer`` to a running server after checking that it answers.
"""

from __future__ import annotations

import atexit
import queue
import subprocess
import sys
import tempfile
import threading
import time

from ._meshcat import meshcat, zmq


class ViewerError(RuntimeError):
    """The meshcat server or the data to show cannot be used.

    The message names the problem (port in use, server not answering, a file
    that is missing or not a biarticular result) and what to do about it.
    """


_SERVER_CODE = """
import sys, warnings
warnings.simplefilter("ignore", DeprecationWarning)
from meshcat.servers.zmqserver import ZMQWebSocketBridge
zmq_url = sys.argv[1] or None
port = int(sys.argv[2]) if sys.argv[2] else None
bridge = ZMQWebSocketBridge(zmq_url=zmq_url, port=port)
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


class MeshcatServer:
    """A meshcat server subprocess owned by this process.

    meshcat's own ``Visualizer()`` starts a server too, but cannot choose the
    web port, prints to stdout, blocks forever on a server that does not
    answer and leaves the process to an ``atexit`` hook. This class starts the
    same server (``meshcat.servers.zmqserver.ZMQWebSocketBridge``) with a
    timeout, a clear error when the port is taken, and ``close()`` (also on
    exit and as a context manager) that terminates it.

    Args:
        port: TCP port of the web page (http://127.0.0.1:port/static/); None
            for meshcat's default search from 7000.
        zmq_port: TCP port of the zmq socket that clients send commands to;
            None for meshcat's default search from 6000.
        timeout: seconds to wait for the server to report its URLs.

    Attributes:
        zmq_url: e.g. ``"tcp://127.0.0.1:6000"``.
        web_url: e.g. ``"http://127.0.0.1:7000/static/"``.
        proc: the ``subprocess.Popen`` of the server.

    Raises:
        ViewerError: the port is in use, or the server did not start.
    """

    def __init__(
        self, port: int | None = None, *, zmq_port: int | None = None, timeout: float = 30.0
    ):
        for name, value in (("port", port), ("zmq_port", zmq_port)):
            if value is not None and not (isinstance(value, int) and 0 < value < 65536):
                raise ValueError(f"{name} must be a TCP port number in 1..65535, got {value!r}")
        zmq_url = f"tcp://127.0.0.1:{zmq_port}" if zmq_port is not None else ""
        self._log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER_CODE, zmq_url, "" if port is None else str(port)],
            stdout=subprocess.PIPE,
            stderr=self._log,
            stdin=subprocess.DEVNULL,
            # Its own session: a Ctrl-C in the terminal reaches us, and we stop it.
            start_new_session=True,
        )
        atexit.register(self.close)
        lines: queue.Queue[str | None] = queue.Queue()

        def read() -> None:
            assert self.proc.stdout is not None
            for raw in self.proc.stdout:
                lines.put(raw.decode("utf-8", "replace").strip())
            lines.put(None)

        threading.Thread(target=read, daemon=True).start()
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        while len(urls) < 2:
            try:
                line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                self.close()
                raise ViewerError(
                    f"the meshcat server did not start within {timeout:g} s"
                ) from None
            if line is None:
                self.proc.wait()
                message = self._failure(port, zmq_port)
                self.close()
                raise ViewerError(message)
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]

    def _failure(self, port: int | None, zmq_port: int | None) -> str:
        self._log.seek(0)
        log = self._log.read().decode("utf-8", "replace")
        if "Address already in use" in log or "Errno 98" in log or "EADDRINUSE" in log:
            which = []
            if port is not None:
                which.append(f"web port {port}")
            if zmq_port is not None:
                which.append(f"zmq port {zmq_port}")
            what = " or ".join(which) or "a port"
            return (
                f"cannot start a meshcat server: {what} is already in use; choose another "
                "with --port, or connect to the running server with --url tcp://127.0.0.1:PORT"
            )
        last = log.strip().splitlines()[-1] if log.strip() else "no output"
        return f"the meshcat server exited with status {self.proc.returncode}: {last}"

    @property
    def running(self) -> bool:
        """True while the server process is alive."""
        return self.proc.poll() is None

    def close(self) -> None:
        """Terminate the server (SIGTERM, then SIGKILL after 5 s) and reap it."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._log.close()
        atexit.unregister(self.close)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Window(meshcat.visualizer.ViewerWindow):
    """meshcat's client window on a server that ``_connect`` checked.

    meshcat's own ``ViewerWindow`` prints the URL, opens a second socket and
    leaves the first unclosed, and waits forever for replies; this one keeps
    one socket with send/receive timeouts and can be closed.
    """

    def __init__(self, zmq_url: str, web_url: str, timeout_ms: int) -> None:
        self.server_proc = None
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.zmq_socket = self.context.socket(zmq.REQ)
        for option, value in (
            (zmq.RCVTIMEO, timeout_ms),
            (zmq.SNDTIMEO, timeout_ms),
            (zmq.LINGER, 0),
        ):
            self.zmq_socket.setsockopt(option, value)
        self.zmq_socket.connect(zmq_url)

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


def _connect(zmq_url: str, timeout: float) -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` on an existing server, after checking it answers.

    meshcat's client would block forever in ``recv`` on a silent URL; a probe
    socket with a receive timeout turns that into a clear error, and the
    client's own socket gets the same timeout for every later command.
    """
    if not isinstance(zmq_url, str) or not zmq_url.startswith(("tcp://", "ipc://")):
        raise ValueError(
            "url must be the zmq URL of a meshcat server, e.g. tcp://127.0.0.1:6000, "
            f"got {zmq_url!r}"
        )
    ms = int(timeout * 1000)
    context = zmq.Context.instance()
    probe = context.socket(zmq.REQ)
    probe.setsockopt(zmq.LINGER, 0)
    probe.setsockopt(zmq.RCVTIMEO, ms)
    probe.setsockopt(zmq.SNDTIMEO, ms)
    try:
        probe.connect(zmq_url)
        probe.send(b"url")
        reply = probe.recv().decode("utf-8", "replace")
    except zmq.ZMQError as exc:
        raise ViewerError(
            f"no meshcat server answers at {zmq_url} (waited {timeout:g} s); start one with "
            "`meshcat-server`, or leave out --url to let biarticular start its own"
        ) from exc
    finally:
        probe.close()
    if not reply.startswith("http"):
        raise ViewerError(f"{zmq_url} answered {reply[:60]!r}, which is not a meshcat server")
    return meshcat.Visualizer(window=_Window(zmq_url, reply, ms))
