"""smactl.sitl: the stable public name of smactl.sim.sitl (run the SITL, serve plants to it).

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT

`from smactl.sitl import Sitl, serve_external_plant` keeps working for plant servers
(docs/external-plant.md) and library users; the code lives in smactl.sim.sitl.
tests/test_host_floors.py checks that no public name is missing.
"""

from smactl.sim.sitl import (  # noqa: F401  (re-exported: the public names)
    HELLO,
    ROOT,
    SITL,
    Profile,
    SimLink,
    Sitl,
    __all__,
    serve_external_plant,
    serve_lockstep,
    write_plant_params,
)
