"""Registers the host-side commands (issue 7) in the `marcha` group: one line in cli.py calls this."""
from __future__ import annotations

import click


def register(main: click.Group) -> None:
    from .cli_demo import demo
    from .cli_legacy import legacy
    from .cli_link import clear, estop, info, sitl_cmd, stop, torque, upload, walk
    from .cli_params import params_cmd
    from .cli_plot import plot
    from .cli_ports import ports
    for cmd in (ports, legacy, params_cmd, plot, sitl_cmd, info, upload, walk, stop, estop, clear, torque, demo):
        main.add_command(cmd)
