"""Every key expression of a session, built from the session name in one place."""

from __future__ import annotations

import re
from dataclasses import dataclass

from schemas.anatomy_model import AnatomyModel
from schemas.base import Message
from schemas.camera_frame import CameraFrame
from schemas.clock_tick import ClockAck, ClockTick
from schemas.estop import EStop
from schemas.exam_event import ExamEvent
from schemas.exam_result import ExamResult
from schemas.fit_request import FitProgress
from schemas.follower_state import FollowerState
from schemas.gui_input import GuiInput
from schemas.leader_command import LeaderCommand
from schemas.link_statistics import LinkStatistics, NetworkSettings
from schemas.site_settings import SiteSettings
from schemas.ultrasound_frame import UltrasoundFrame
from schemas.vf_status import VFStatus
from schemas.vf_switch import VFSwitch

ROOT = "pleura"
FIT = f"{ROOT}/anatomy/fit"
"""Queryable of the anatomy service (not per session: one fitter serves many)."""

_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


def check_name(name: str, what: str = "session", *, wildcard: bool = False) -> str:
    """A name usable as one key chunk; with `wildcard`, "*" (any one chunk) is allowed."""
    if wildcard and name == "*":
        return name
    if not _NAME.match(name):
        raise ValueError(
            f"{what} name {name!r} must be letters, digits, '_', '.' or '-' "
            "(no '/', '*', '$', '?', '#')"
        )
    return name


def _site(site: str) -> str:
    return check_name(site, "site", wildcard=True)


@dataclass(frozen=True)
class SessionKeys:
    """Key expressions of one session, e.g. `SessionKeys("lab1").leader_cmd`."""

    session: str

    def __post_init__(self) -> None:
        check_name(self.session)

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.session}"

    @property
    def all(self) -> str:
        return f"{self.prefix}/**"

    @property
    def leader_cmd(self) -> str:
        return f"{self.prefix}/leader/cmd"

    @property
    def leader_gui_input(self) -> str:
        """The browser GUI's gizmo pose and clutch (GuiInput), read by the browser device."""
        return f"{self.prefix}/leader/gui_input"

    @property
    def follower_state(self) -> str:
        return f"{self.prefix}/follower/state"

    @property
    def follower_vf(self) -> str:
        return f"{self.prefix}/follower/vf"

    @property
    def vf_switch(self) -> str:
        """VF on/off for the session's follower (VFSwitch)."""
        return f"{self.prefix}/follower/vf_switch"

    @property
    def follower_us(self) -> str:
        return f"{self.prefix}/follower/us"

    def follower_camera(self, index: int) -> str:
        return f"{self.prefix}/follower/camera/{int(index)}"

    @property
    def anatomy_model(self) -> str:
        return f"{self.prefix}/anatomy/model"

    @property
    def anatomy_latest(self) -> str:
        """Queryable answering the current AnatomyModel to late joiners."""
        return f"{self.prefix}/anatomy/model/latest"

    def fit_progress(self, job_id: str) -> str:
        return f"{self.prefix}/anatomy/progress/{check_name(job_id, 'job')}"

    @property
    def exam_events(self) -> str:
        return f"{self.prefix}/exam/events"

    @property
    def exam_result(self) -> str:
        """One ExamResult per finished (or aborted) exam."""
        return f"{self.prefix}/exam/result"

    def net_stats(self, site: str) -> str:
        return f"{self.prefix}/net/{_site(site)}/stats"

    def net_settings(self, site: str) -> str:
        return f"{self.prefix}/net/{_site(site)}/settings"

    def net_settings_latest(self, site: str) -> str:
        """Read-only queryable: the network rules in force at a site."""
        return f"{self.prefix}/net/{_site(site)}/settings/latest"

    def net_control(self, site: str) -> str:
        """Queryable: get or set the injected-network rules of a site at run time."""
        return f"{self.prefix}/net/{_site(site)}/control"

    def settings(self, site: str) -> str:
        return f"{self.prefix}/settings/{_site(site)}"

    def settings_latest(self, site: str) -> str:
        return f"{self.prefix}/settings/{_site(site)}/latest"

    def alive(self, site: str) -> str:
        return f"{self.prefix}/alive/{_site(site)}"

    @property
    def estop(self) -> str:
        return f"{self.prefix}/estop"

    @property
    def clock(self) -> str:
        return f"{self.prefix}/clock/tick"

    def clock_ack(self, site: str) -> str:
        return f"{self.prefix}/clock/ack/{_site(site)}"


def session_of(key: str) -> str | None:
    parts = key.split("/")
    if len(parts) >= 3 and parts[0] == ROOT and parts[1] != "anatomy":
        return parts[1]
    return None


def remap_session(key: str, new_session: str) -> str:
    """The same key in another session (replay --remap-session)."""
    check_name(new_session)
    parts = key.split("/")
    if session_of(key) is None:
        return key
    parts[1] = new_session
    return "/".join(parts)


_SUFFIX_SCHEMAS: list[tuple[str, type[Message]]] = [
    ("leader/cmd", LeaderCommand),
    ("leader/gui_input", GuiInput),
    ("follower/state", FollowerState),
    ("follower/vf", VFStatus),
    ("follower/vf_switch", VFSwitch),
    ("follower/us", UltrasoundFrame),
    ("anatomy/model", AnatomyModel),
    ("exam/events", ExamEvent),
    ("exam/result", ExamResult),
    ("estop", EStop),
    ("clock/tick", ClockTick),
]


def expected_schema(key: str) -> type[Message] | None:
    """The schema a session key carries, or None where several are allowed."""
    if session_of(key) is None:
        return None
    rest = key.split("/", 2)[2]
    for suffix, cls in _SUFFIX_SCHEMAS:
        if rest == suffix:
            return cls
    parts = rest.split("/")
    if parts[0] == "net" and len(parts) == 3:
        return {"stats": LinkStatistics, "settings": NetworkSettings}.get(parts[2])
    if parts[0] == "settings" and len(parts) == 2:
        return SiteSettings
    if parts[:2] == ["follower", "camera"] and len(parts) == 3:
        return CameraFrame
    if parts[:2] == ["clock", "ack"]:
        return ClockAck
    if parts[:2] == ["anatomy", "progress"]:
        return FitProgress
    return None
