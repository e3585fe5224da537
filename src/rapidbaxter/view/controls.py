"""The live view's controls: pause, resume and cancel the run, and pace the simulation.

Each browser gets controls of its own (what one types is not shown to another). On
loopback anyone who can open the page is on this computer; with ``--host`` the page is
reachable from the network, and the commands that make the robot move or stop —
resume, speed, cancel — need the token printed in the terminal. Pause never needs it:
stopping the clock is always safe.
"""

from __future__ import annotations

import hmac
import ipaddress
import logging
import secrets
from dataclasses import dataclass, field
from typing import Any

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.robot import Robot, SimRobot
from rapidbaxter.tasks import StateMachine

log = logging.getLogger(__name__)

SPEEDS = {"¼×": 0.25, "½×": 0.5, "1×": 1.0, "2×": 2.0, "4×": 4.0, "max": None}
"""The speed buttons: robot seconds per wall second (1× is real time; max: as fast as
the simulation computes)."""


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class ViewOptions:
    """Where and how the live view is served.

    Attributes:
        port: TCP port (the next free one if it is taken).
        host: the address to listen on; loopback by default. Any other address exposes
            the view, and its commands then need :attr:`token`.
        rate: page updates per wall second.
        token: the commands' token off loopback (None: a random one).
    """

    port: int = 8080
    host: str = "127.0.0.1"
    rate: float = 15.0
    token: str | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not 0 < self.port < 65536:
            raise ConfigurationError(f"--port must be in 1..65535, got {self.port}")
        if not 1.0 <= self.rate <= 60.0:
            raise ConfigurationError(f"the view's rate must be 1..60 Hz, got {self.rate}")
        if self.token is None and not is_loopback(self.host):
            object.__setattr__(self, "token", secrets.token_urlsafe(12))

    @property
    def guarded(self) -> bool:
        """Whether commands need the token (the view is exposed beyond loopback)."""
        return not is_loopback(self.host)


class Controls:
    """The control panel of each connected browser."""

    def __init__(self, server: Any, robot: Robot, options: ViewOptions) -> None:
        self.server, self.robot, self.options = server, robot, options
        self.machine: StateMachine | None = None
        self.commands: list[str] = []
        """Commands obeyed, in order (``pause``, ``resume``, ``speed 2.0``, ``cancel``)."""
        server.on_client_connect(self._panel)

    @property
    def sim(self) -> SimRobot | None:
        return self.robot if isinstance(self.robot, SimRobot) else None

    def pacing(self) -> str:
        sim = self.sim
        if sim is None:
            return "robot time"
        if sim.paused:
            return "**paused**"
        return "as fast as it computes" if sim.speed is None else f"{sim.speed:g}× real time"

    def _panel(self, client: Any) -> None:
        gui = client.gui
        sim = self.sim
        with gui.add_folder("Controls", order=-1):
            token = gui.add_text("token", initial_value="") if self.options.guarded else None
            pause = gui.add_button("Pause", disabled=sim is None)
            resume = gui.add_button("Resume", disabled=sim is None)
            speed = gui.add_button_group("speed", tuple(SPEEDS), visible=sim is not None,
                                         hint="robot seconds per wall second")  # fmt: skip
            cancel = gui.add_button("Cancel the run", color="red")

        def allowed(what: str) -> bool:
            if not self.options.guarded:
                return True
            assert token is not None and self.options.token is not None
            if hmac.compare_digest(str(token.value), self.options.token):
                return True
            client.add_notification(
                title=f"{what}: the token is wrong",
                body="Type the token the terminal printed when the view started.",
                color="red",
            )
            log.warning(
                "live view: %s refused (wrong token) from client %s", what, client.client_id
            )
            return False

        @pause.on_click
        def _(_: Any) -> None:
            if sim is not None:
                sim.pause()
                self.commands.append("pause")

        @resume.on_click
        def _(_: Any) -> None:
            if sim is not None and allowed("resume"):
                sim.resume()
                self.commands.append("resume")

        @speed.on_click
        def _(event: Any) -> None:
            if sim is not None and allowed("speed"):
                chosen = SPEEDS[str(speed.value)]
                sim.set_speed(chosen)
                self.commands.append(f"speed {chosen}")

        @cancel.on_click
        def _(_: Any) -> None:
            if self.machine is not None and allowed("cancel"):
                log.warning("live view: the run was cancelled from the browser")
                self.commands.append("cancel")
                if sim is not None and sim.paused:
                    sim.resume()  # a cancelled machine must run to stop
                self.machine.cancel()
