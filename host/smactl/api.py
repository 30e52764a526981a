"""smactl.api: the stable public name of the device API, smactl.device.api.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

`from smactl import api` and `import smactl.api` keep working for library users and the
docs' examples, with every public name they had; the code lives in smactl.device.api
(connect(device) -> Device). tests/test_host_floors.py checks that none is missing.
"""

from smactl.device.api import (  # noqa: F401  (re-exported: the public names)
    ALL_SIGNALS,
    HEARTBEAT_S,
    MOVE_MAX_S,
    PRESET_START_DEG,
    STREAM_LEAD_TICKS,
    TICK_MASK,
    WATCHED,
    BadInputError,
    CancelledError,
    Device,
    DeviceError,
    DeviceFaultError,
    DeviceVanishedError,
    LinkError,
    LinkStats,
    MismatchError,
    MissingPackageError,
    NoDeviceError,
    OutOfStrokeError,
    OverriddenError,
    Params,
    ParamValue,
    ParamValueError,
    PortBusyError,
    Profile,
    ProfileLawError,
    RunResult,
    SmactlError,
    SubscriberError,
    Subscription,
    Telemetry,
    UnsupportedError,
    UsageError,
    __all__,
    check_moves,
    check_value,
    connect,
    identified,
    load_json_object,
    load_profile,
    param_named,
    parse_value,
    tick_add,
    ticks_until,
    write_file_atomic,
)
