"""smactl: host tools, simulated rig and experiments for the TDE-HTSMC SMA actuator controller.

Copyright (C) 2026 smactl authors
SPDX-License-Identifier: MIT
"""

__version__ = "0.1.0"
