"""pleura's wire contract: pydantic models, msgpack codec, key expressions.

The only thing the services share on the wire. Import from here:
`from schemas import LeaderCommand, encode, decode, SessionKeys`.
"""

from schemas.anatomy_model import AnatomyModel, ExamPoint, RibTube
from schemas.base import Message, StreamMessage, registry, schema_class
from schemas.camera_frame import CameraFrame
from schemas.clock_tick import ClockAck, ClockTick
from schemas.codec import decode, encode, peek_schema, to_dict
from schemas.encoding import encoding_for, parse_encoding
from schemas.errors import (
    MalformedPayload,
    MissingField,
    NewerMajorVersion,
    NonFinite,
    OutOfRange,
    PayloadError,
    UnexpectedSchema,
    UnknownSchema,
    WrongShape,
    WrongType,
)
from schemas.estop import EStop
from schemas.exam_event import ExamEvent
from schemas.exam_result import ExamResult, PointResult
from schemas.fit_request import Capture, FitProgress, FitReply, FitRequest
from schemas.follower_state import FollowerState
from schemas.gui_input import GuiInput
from schemas.keys import FIT, SessionKeys, expected_schema, remap_session, session_of
from schemas.leader_command import LeaderCommand
from schemas.link_statistics import (
    GilbertElliott,
    LatencyRule,
    LinkStatistics,
    NetworkSettings,
    StreamStatistics,
)
from schemas.site_settings import SiteSettings
from schemas.ultrasound_frame import UltrasoundFrame
from schemas.vf_status import VFStatus
from schemas.vf_switch import VFSwitch

__all__ = [
    "FIT",
    "AnatomyModel",
    "CameraFrame",
    "Capture",
    "ClockAck",
    "ClockTick",
    "EStop",
    "ExamEvent",
    "ExamPoint",
    "ExamResult",
    "FitProgress",
    "FitReply",
    "FitRequest",
    "FollowerState",
    "GilbertElliott",
    "GuiInput",
    "LatencyRule",
    "LeaderCommand",
    "LinkStatistics",
    "MalformedPayload",
    "Message",
    "MissingField",
    "NetworkSettings",
    "NewerMajorVersion",
    "NonFinite",
    "OutOfRange",
    "PayloadError",
    "PointResult",
    "RibTube",
    "SessionKeys",
    "SiteSettings",
    "StreamMessage",
    "StreamStatistics",
    "UltrasoundFrame",
    "UnexpectedSchema",
    "UnknownSchema",
    "VFStatus",
    "VFSwitch",
    "WrongShape",
    "WrongType",
    "decode",
    "encode",
    "encoding_for",
    "expected_schema",
    "parse_encoding",
    "peek_schema",
    "registry",
    "remap_session",
    "schema_class",
    "session_of",
    "to_dict",
]
