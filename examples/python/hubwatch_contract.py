"""The hubwatch message contract for Python publishers (iceoryx2==0.10.0).

Mirrors `src/contract/` of the hubwatch crate; `hubwatch contract --json` is the reference and
`tests/hardware.rs` checks every size and field offset here against it. Import these classes
from this module (never define them in `__main__`: that left DEAD nodes behind in our tests).

Times are CLOCK_MONOTONIC nanoseconds (`time.monotonic_ns()` on Linux). `seq` starts at 0 and
goes up by one per message of a publisher; a gap is counted as loss downstream.
"""

import ctypes
import math

import iceoryx2 as iox2

ICEORYX2_VERSION = "0.10.0"
ACCEL_PREFIX = "hubwatch/accel/"
IMPEDANCE_PREFIX = "hubwatch/impedance/"
MAX_SWEEP_POINTS = 1601
# Spare subscriber slots every service keeps for tools (echo, hz, check-source, record).
TOOL_SLOTS = 4


class AccelSample(ctypes.Structure):
    """One tip-accelerometer reading on hubwatch/accel/<sensor> (32 bytes)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("t_acq_ns", ctypes.c_uint64),
        ("accel_mps2", ctypes.c_double),
        ("sensor_id", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "hubwatch.AccelSample.v1"


class SweepHeader(ctypes.Structure):
    """User header of one impedance sweep on hubwatch/impedance/<bolt> (56 bytes)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("t_acq_ns", ctypes.c_uint64),
        ("bolt_id", ctypes.c_uint32),
        ("n_points", ctypes.c_uint32),
        ("f_start_hz", ctypes.c_double),
        ("f_stop_hz", ctypes.c_double),
        ("excitation_v", ctypes.c_double),
        ("flags", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "hubwatch.SweepHeader.v1"


class ImpedancePoint(ctypes.Structure):
    """One point of a sweep: the payload is a slice of these, strictly increasing freq_hz."""

    _fields_ = [
        ("freq_hz", ctypes.c_double),
        ("z_re_ohm", ctypes.c_double),
        ("z_im_ohm", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "hubwatch.ImpedancePoint.v1"


CONTRACT_TYPES = [AccelSample, SweepHeader, ImpedancePoint]


def accel_buffer(rate_hz: float, buffer_s: float) -> int:
    """Subscriber buffer of the accel service: `Qos::accel(rate_hz, buffer_s)` in Rust."""
    return max(int(math.ceil(rate_hz * buffer_s)), 64)


def create_node(prefix: str):
    """A node under the set's iceoryx2 prefix (`global.prefix` in hubwatch.toml)."""
    cfg = iox2.config.default()
    cfg.global_cfg.prefix = iox2.FileName.new(prefix)
    return iox2.NodeBuilder.new().config(cfg).create(iox2.ServiceType.Ipc)


def open_accel(node, sensor_id: int, rate_hz: float, buffer_s: float):
    """The accel service with exactly the QoS of `Qos::accel` (the creator fixes it)."""
    name = iox2.ServiceName.new(f"{ACCEL_PREFIX}{sensor_id}")
    return (
        node.service_builder(name)
        .publish_subscribe(AccelSample)
        .history_size(0)
        .subscriber_max_buffer_size(accel_buffer(rate_hz, buffer_s))
        .enable_safe_overflow(True)
        .max_publishers(2)
        .max_subscribers(2 + TOOL_SLOTS)
        .max_nodes(16)
        .open_or_create()
    )


def open_impedance(node, bolt_id: int):
    """The sweep service of one bolt with exactly the QoS of `Qos::impedance`."""
    name = iox2.ServiceName.new(f"{IMPEDANCE_PREFIX}{bolt_id}")
    return (
        node.service_builder(name)
        .publish_subscribe(iox2.Slice[ImpedancePoint])
        .user_header(SweepHeader)
        .history_size(1)
        .subscriber_max_buffer_size(8)
        .enable_safe_overflow(True)
        .max_publishers(2)
        .max_subscribers(2 + TOOL_SLOTS)
        .max_nodes(16)
        .open_or_create()
    )


def open_event(node, service_name: str):
    """The event service of the same name that wakes blocking consumers (hubwatch's
    `transport::ports` uses these limits; they must match)."""
    return (
        node.service_builder(iox2.ServiceName.new(service_name))
        .event()
        .max_notifiers(16)
        .max_listeners(8)
        .max_nodes(24)
        .open_or_create()
    )
