"""Which URScript builtins exist from which software version: URScript's rows of the version table.

A builtin without a row exists on every generation the emulator runs. A row names the first
CB3 (3.x), e-series (5.x) and, where it differs from the 5.x release it tracks, PolyScope X
(10.x) release that has the function (:class:`rtde_emu.versions.Since`). On an older version
the name is unknown to the compiler, as on that controller: the program is refused with
``compile_error_name_not_found:<name>:`` at the call's line and column. A program may still
define a function of that name itself.

Only functions whose first version real clients document are listed, because a wrong row
would refuse programs that real controllers run. The sources are the version guards of UR's
client library's control script (``{% if ROBOT_SOFTWARE_VERSION >= ... %}``) and the
per-line version tags of ur_rtde's control script (``$5.10``, ``$5.10|3.15``: e-series from
5.10, CB3 from 3.15; a 5.x-only tag means the function does not exist on CB3). Functions
that UR's control script calls unguarded on CB3 3.14 (``tool_contact``, ``zero_ftsensor``,
``force_mode_set_gain_scaling``, ``end_freedrive_mode``, ``get_steptime``) exist there and
have no row, whatever a client's tag says.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from rtde_emu.versions import Since, Version

_FROM_5_10 = Since(cb3=None, e_series=(5, 10, 0))

SCRIPT_SINCE: Mapping[str, Since] = MappingProxyType(
    {
        # UR's client library: set_payload below 5.10, set_target_payload from 5.10; ur_rtde $5.10
        "set_target_payload": _FROM_5_10,
        "get_target_payload_inertia": _FROM_5_10,
        # ur_rtde $5.0 (e-series only)
        "get_target_payload": Since(cb3=None, e_series=(5, 0, 0)),
        "get_target_payload_cog": Since(cb3=None, e_series=(5, 0, 0)),
        # ur_rtde $5.10 (the freedrive status; freedrive_mode itself exists on CB3)
        "get_freedrive_status": _FROM_5_10,
        # ur_rtde $5.10|3.15
        "get_inverse_kin_has_solution": Since(cb3=(3, 15, 0), e_series=(5, 10, 0)),
        # ur_rtde $5.3
        "get_target_waypoint": Since(cb3=None, e_series=(5, 3, 0)),
        # ur_rtde $3.6
        "get_tcp_offset": Since(cb3=(3, 6, 0), e_series=(5, 0, 0)),
        # ur_rtde $3.5
        "force_mode_set_damping": Since(cb3=(3, 5, 0), e_series=(5, 0, 0)),
        # UR's client library: from 3.14.1 and 5.9.1, enable_external_ft_sensor before
        "ft_rtde_input_enable": Since(cb3=(3, 14, 1), e_series=(5, 9, 1)),
        # UR's client library: OptiMove from 5.21.0 and 10.8.0 (the 10.x row follows 5.21)
        "optimovej": Since(cb3=None, e_series=(5, 21, 0)),
        "optimovel": Since(cb3=None, e_series=(5, 21, 0)),
        # UR's client library: direct_torque from 5.23.0 and 10.11.0
        "direct_torque": Since(cb3=None, e_series=(5, 23, 0)),
    }
)


def script_has(name: str, version: Version | None) -> bool:
    """Whether the controller software ``version`` knows builtin ``name`` (None: any version)."""
    row = SCRIPT_SINCE.get(name)
    return row is None or row.available(version)
