"""Starting ``roscore`` and ``rapidbaxter sim-server`` as child processes (for tests,
benchmarks and a one-command try-out)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from rapidbaxter.errors import RobotUnreachable

READY = "sim-server: ready"


def _end(proc: subprocess.Popen[bytes], grace: float = 10.0) -> None:
    """End ``proc``'s process group: SIGINT, then SIGKILL after ``grace`` seconds."""
    if proc.poll() is not None:
        return
    if grace > 0:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(grace)
            return
        except subprocess.TimeoutExpired:
            pass
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def master_up(uri: str, timeout: float = 0.5) -> bool:
    import xmlrpc.client

    old = socket.getdefaulttimeout()
    socket.setdefaulttimeout(timeout)
    try:
        xmlrpc.client.ServerProxy(uri).getPid("/probe")
        return True
    except OSError:
        return False
    finally:
        socket.setdefaulttimeout(old)


class Roscore:
    """``roscore`` on a free loopback port; sets ``ROS_MASTER_URI`` and ``ROS_IP`` in
    this process's environment while it runs."""

    def __init__(self, timeout: float = 20.0) -> None:
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self._home = tempfile.TemporaryDirectory(prefix="roscore-")
        env = dict(os.environ, ROS_MASTER_URI=self.uri, ROS_IP="127.0.0.1",
                   ROS_HOME=self._home.name)  # fmt: skip
        self.log = Path(self._home.name) / "roscore.log"
        self._proc = subprocess.Popen(
            ["roscore", "-p", str(self.port)],
            env=env,
            stdout=self.log.open("w"),
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        deadline = time.monotonic() + timeout
        while not master_up(self.uri):
            if self._proc.poll() is not None or time.monotonic() > deadline:
                _end(self._proc)
                self._home.cleanup()
                raise RobotUnreachable(f"roscore did not start: {self.log.read_text()[-500:]}")
            time.sleep(0.1)
        self._saved = {k: os.environ.get(k) for k in ("ROS_MASTER_URI", "ROS_IP")}
        os.environ["ROS_MASTER_URI"] = self.uri
        os.environ["ROS_IP"] = "127.0.0.1"

    def stop(self) -> None:
        _end(self._proc)
        for k, v in self._saved.items():  # the environment as it was
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        self._home.cleanup()


@contextlib.contextmanager
def ensure_master() -> Iterator[str]:
    """The ROS master of ``ROS_MASTER_URI`` if one answers, else a :class:`Roscore`
    of our own for the duration."""
    uri = os.environ.get("ROS_MASTER_URI")
    if uri and master_up(uri):
        os.environ.setdefault("ROS_IP", "127.0.0.1")
        yield uri
        return
    core = Roscore()
    try:
        yield core.uri
    finally:
        core.stop()


class SimServerProcess:
    """``rapidbaxter sim-server`` in a child process, on the ``ROS_MASTER_URI`` of this
    process; :meth:`kill` ends it abruptly (a robot that vanishes)."""

    def __init__(
        self,
        scenario: str = "rainbow",
        *,
        seed: int = 0,
        pieces: int | None = None,
        realism: str | None = None,
        stamp_offset: float = 0.0,
        timeout: float = 60.0,
        view_port: int | None = None,
    ) -> None:
        args = [sys.executable, "-m", "rapidbaxter.cli", "sim-server", "--scenario", scenario,
                "--seed", str(seed), "--stamp-offset", str(stamp_offset)]  # fmt: skip
        if view_port is not None:  # the served robot watched live on this port
            args += ["--view", "--view-port", str(view_port)]
        if pieces is not None:
            args += ["--pieces", str(pieces)]
        if realism is not None:
            args += ["--realism", realism]
        self._log = tempfile.NamedTemporaryFile("w+", prefix="sim-server-", suffix=".log")  # noqa: SIM115 (lives as long as the child)
        self._proc = subprocess.Popen(
            args, stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True
        )
        deadline = time.monotonic() + timeout
        while READY not in self.output():
            if self._proc.poll() is not None or time.monotonic() > deadline:
                out = self.output()
                self.kill()
                raise RobotUnreachable(f"the sim-server did not start:\n{out[-2000:]}")
            time.sleep(0.1)

    def output(self) -> str:
        self._log.seek(0)
        return self._log.read()

    @property
    def running(self) -> bool:
        return self._proc.poll() is None

    def kill(self) -> None:
        _end(self._proc, grace=0.0)

    def stop(self) -> None:
        """End it cleanly (SIGINT), or kill it after 10 s."""
        _end(self._proc)
        self._log.close()

    def __enter__(self) -> SimServerProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
